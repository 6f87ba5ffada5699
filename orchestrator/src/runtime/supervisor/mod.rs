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
//! runs. The rules live in plain parts, each with its own tests, that take events in and
//! give decisions back: [`handshake`] (who is who, what a hello gets), [`clock`] (the next
//! step, the reports waiting for it, how far the clock is open, a stall), [`recovery`]
//! (deaths, restarts, replacements and the Recovering phase), [`chaos`] and [`tally`]. The
//! [`Supervisor`] owns the ports, the children and the run folder: on each wake-up it looks
//! at its phase once ([`Supervisor::on_wake`]) and does the input and output the parts ask
//! for.

mod chaos;
mod clock;
mod handshake;
mod recovery;
mod tally;

use crate::runtime::children::{proc_stats, role_name, Children, Launcher};
use crate::runtime::cleanup::{Ended, Rounds};
use crate::runtime::config::{HostOptions, RunNamespace, RunOptions};
use crate::runtime::progress::progress_bar;
use crate::runtime::record::{merge, Recorder};
use crate::runtime::view::ViewPublisher;
use crate::runtime::world::start_states;
use crate::schema::{self, Fault, FaultLine};
use anyhow::{anyhow, bail, Context, Result};
use chaos::Chaos;
use clock::{Clock, Report};
use handshake::{Answer, Handshake, Refusal};
use msgs::ipc::{self, Flow, Notifier, Publisher, Request, RunBus, Server, Subscriber, WaitStats, Waiter, Wake};
use msgs::{service, Control, Hello, Role, RunConfig, TileId, ToOrchestrator};
use recovery::{Death, Policy, Recovery, Replacement, CLEANUP_GIVE_UP};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::time::{Duration, Instant};
use tally::Tally;
use tracing::{info, warn};

/// Where the run is (the diagram above), as its parts tell it: the clock not started yet,
/// running, or frozen while place agents are replaced. Told, not kept, so that it cannot
/// disagree with them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Handshake,
    Running,
    Recovering,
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
    /// The UAVs' healed wake-ups (a place agent's come with its step reports).
    heals: msgs::board::ProgressBoard,
    /// Counts every control message after it is sent, so that agents read the control
    /// topic only when it holds something (`msgs::board::ControlGate`).
    control_gate: msgs::board::ControlGate,
}

impl Ports {
    fn open(bus: &RunBus, o: &RunOptions, tiles: &[TileId], run_cfg: &RunConfig) -> Result<Ports> {
        Ok(Ports {
            config: bus.server(&service::config_served(run_cfg)).context("creating the config service")?,
            control: bus.publisher(&service::control()).context("control publisher")?,
            reports: bus.subscriber(&service::reports(&o.scenario, &o.tiling)).context("reports subscriber")?,
            tile_events: tiles
                .iter()
                .map(|&t| bus.notifier(&service::tile_event(t)))
                .collect::<Result<_, _>>()
                .context("tile notifiers")?,
            uav_events: (0..o.scenario.n_uavs() as u16)
                .map(|k| bus.notifier(&service::uav_event(k)))
                .collect::<Result<_, _>>()
                .context("uav notifiers")?,
            heals: msgs::board::ProgressBoard::open_heals(&bus.cfg.global.prefix.to_string(), o.scenario.n_uavs()).context("heal board")?,
            control_gate: msgs::board::ControlGate::open(&bus.cfg.global.prefix.to_string()).context("control board")?,
        })
    }
}

pub struct Supervisor<'a> {
    o: &'a RunOptions,
    children: &'a mut Children,
    launcher: Launcher,
    bus: RunBus,
    ports: Ports,
    rec: Recorder,
    /// The start-of-run configuration, every agent's first answer.
    run_cfg: RunConfig,
    handshake: Handshake,
    clock: Clock,
    recovery: Recovery,
    chaos: Chaos,
    /// iceoryx2's dead-node cleanup in every host's namespace, in rounds on a thread of
    /// its own; a replacement starts once a round that began after the death came back.
    cleanup: Rounds<usize>,
    /// The hellos of restarting UAVs, answered once a place agent says where each resumes.
    waiting: BTreeMap<u16, Request<RunConfig>>,
    tally: Tally,
    stats: WaitStats,
    pb: indicatif::ProgressBar,
    /// Frames for `orchestrator watch` (never blocks, never changes the run).
    view: ViewPublisher,
    /// `locks/<run>.status`, for `orchestrator ps`.
    status: crate::runtime::status::StatusFile,
    /// The deaths being recovered from (pid, status, step), for the one line that tells it.
    deaths: HashMap<Role, (u32, String, u32)>,
    begin: Instant,
    /// This process's CPU time when the clock started (`ipc::cpu_of_self`), and each agent's
    /// then, by pid: a step's CPU leaves the start-up out.
    cpu_begin: f64,
    cpu_at_clock: HashMap<u32, f64>,
    /// The machine's CPU time then: what the hypervisor took during the run.
    machine_at_clock: Option<ipc::MachineCpu>,
}

/// iceoryx2's dead-node cleanup of every host's namespace of the run, as rounds.
/// `SWARM_CLEANUP_DELAY_MS` (fault injection, for tests): every round takes at least that
/// long, as on a machine too loaded to give the cleanup its time.
fn cleanup_rounds(namespace: &RunNamespace) -> Result<Rounds<usize>> {
    let cfgs = namespace.host_configs();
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

/// How long the supervisor stands still for iceoryx2's dead-node cleanup after a death (it
/// takes milliseconds; under load with dozens of dead nodes, seconds). Longer, and the
/// replacement waits for the round on the supervisor's ticks instead.
const CLEANUP_WAIT: Duration = Duration::from_millis(500);

/// The nice value of the cleanup's thread, where the process may lower it.
const CLEANUP_NICE: i32 = -10;

/// The configuration every agent is first given.
fn run_config(o: &RunOptions) -> RunConfig {
    RunConfig {
        scenario: o.scenario.clone(),
        tiling: o.tiling.clone(),
        steps: o.steps,
        dump_steps: o.field_steps(),
        lookahead: o.lookahead,
        resume: None,
        orchestrator_pid: std::process::id(),
        epoch: 0,
        tile_resume: None,
        checkpoints: o.multi.restart_places,
        lose_at: o.lose_at,
        lose_uavs: o.lose_uavs.clone(),
        hosts: o.multi.hosts.hosts,
        sched: o.multi.sched,
    }
}

/// How the agents of the run are started: replacements are started from here even when a
/// launch script started the originals; a launcher that starts the agents itself hands
/// them and us the same token.
fn launcher(o: &RunOptions, run_cfg: &RunConfig) -> Result<Launcher> {
    let plan = run_cfg.plan();
    Ok(Launcher {
        bin: crate::runtime::children::bin_dir(o)?,
        run: o.namespace.name().to_string(),
        token: match ipc::run_token() {
            0 => ipc::new_run_token(),
            t => t,
        },
        router: router_endpoint(&o.multi.hosts)?,
        netns: o.multi.hosts.netns.clone(),
        plan: plan.is_multi_host().then_some(plan),
    })
}

impl<'a> Supervisor<'a> {
    /// Open the orchestrator's ports, start the agents (unless a launch script does) and
    /// write step 0.
    pub fn start(o: &'a RunOptions, children: &'a mut Children) -> Result<(Supervisor<'a>, Waiter)> {
        let m = &o.multi;
        let tiles: Vec<TileId> = o.tiling.tiles().collect();
        let begin = Instant::now();
        let run_cfg = run_config(o);
        let bus =
            o.namespace.node("orchestrator").with_context(|| format!("creating the node of run {}", o.namespace.name()))?.for_run(&run_cfg);
        let ports = Ports::open(&bus, o, &tiles, &run_cfg)?;
        let waiter = Waiter::new(vec![bus.listener(&service::orchestrator_event()).context("orchestrator listener")?], ipc::AGENT_TICK)?;
        info!(ms = begin.elapsed().as_millis() as u64, "start-up: the orchestrator's services are up");
        // The gateways first: every agent of another host reaches the orchestrator through its own.
        let plan = run_cfg.plan();
        let mut roles: Vec<Role> = if plan.is_multi_host() { (0..plan.hosts()).map(Role::Gateway).collect() } else { Vec::new() };
        roles.extend(tiles.iter().map(|&t| Role::Place(t)));
        roles.extend((0..o.scenario.n_uavs() as u16).map(Role::Uav));
        let launcher = launcher(o, &run_cfg)?;
        if m.spawn {
            for &role in &roles {
                children.spawn(role, launcher.cmd(role)?)?;
            }
            info!(agents = roles.len(), ms = begin.elapsed().as_millis() as u64, "start-up: agents spawned");
        }
        let mut rec = Recorder::create(&o.out, &o.scenario, &start_states(&o.scenario))?;
        rec.plan_loss(o.lose_at, &o.lose_uavs);
        rec.plan_fields(&o.dump_steps, &o.frame_steps)?;
        let view = ViewPublisher::new(&bus, o, &roles);
        let now = Instant::now();
        let policy = Policy { respawn_uavs: m.respawn_uavs, restart_places: m.restart_places, lose_uavs: o.lose_uavs.clone() };
        let sup = Supervisor {
            handshake: Handshake::new(roles, launcher.token, m.handshake_timeout, now),
            clock: Clock::new(o.steps, o.lookahead, tiles, m.stall_timeout, now),
            recovery: Recovery::new(policy, run_cfg.clone()),
            chaos: Chaos::new(m.chaos_every, m.chaos_seed, o.steps),
            cleanup: cleanup_rounds(&o.namespace)?,
            waiting: BTreeMap::new(),
            launcher,
            bus,
            ports,
            rec,
            run_cfg,
            view,
            begin,
            cpu_begin: ipc::cpu_of_self(),
            cpu_at_clock: HashMap::new(),
            machine_at_clock: None,
            tally: Tally::default(),
            stats: WaitStats::default(),
            pb: progress_bar(o.progress, o.steps),
            status: crate::runtime::status::StatusFile::new(o),
            deaths: HashMap::new(),
            o,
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
            let next = self.clock.next();
            bail!("interrupted at step {next}; the run folder holds steps 1..{}", next - 1);
        }
        self.finish()
    }

    fn phase(&self) -> Phase {
        match (self.clock.started(), self.recovery.recovering()) {
            (None, _) => Phase::Handshake,
            (Some(_), false) => Phase::Running,
            (Some(_), true) => Phase::Recovering,
        }
    }

    /// Everything one wake-up can move on: what the phase takes in, then on a tick the
    /// supervision.
    fn on_wake(&mut self, wake: Wake) -> Result<Flow> {
        let flow = match self.phase() {
            Phase::Handshake => self.handshake_wake()?,
            Phase::Running => {
                self.on_hellos()?;
                self.running()?
            }
            Phase::Recovering => self.recovering_wake()?,
        };
        if flow == Flow::Continue && wake == Wake::Tick {
            self.supervise()?;
        }
        Ok(flow)
    }

    /// Agents are starting: each hello is answered with the configuration; once every role
    /// is ready the clock starts, and the run goes on in this wake-up.
    fn handshake_wake(&mut self) -> Result<Flow> {
        let greeted = self.handshake.all_said_hello();
        self.on_hellos()?;
        if !greeted && self.handshake.all_said_hello() {
            let ms = self.begin.elapsed().as_millis() as u64;
            info!(agents = self.handshake.roles().len(), ms, "start-up: every agent said hello");
        }
        if !self.handshake.all_ready() {
            self.on_reports()?;
            return Ok(Flow::Continue);
        }
        self.start_clock()?;
        self.running()
    }

    /// The clock runs (hellos taken in already): reports merged into the run folder,
    /// restarting UAVs located, then [`Supervisor::go_on`].
    fn running(&mut self) -> Result<Flow> {
        self.on_reports()?;
        self.record_complete_steps()?;
        // A place agent always knows where a UAV is (the one that expects its next query,
        // also after the last step); a `Locate` lost to a full control buffer is asked again.
        for k in self.recovery.locate_again(Instant::now()) {
            self.broadcast(Control::Locate(k), Audience::Tiles)?;
        }
        self.go_on()
    }

    /// Place agents or gateways are being replaced: nothing is recorded; once every
    /// replacement is ready, everyone rolls back and the run goes on.
    fn recovering_wake(&mut self) -> Result<Flow> {
        self.on_hellos()?;
        self.on_reports()?;
        if self.finish_recovery()? {
            return self.go_on();
        }
        self.advance_clock()?;
        Ok(Flow::Continue)
    }

    /// Restarted UAVs answered, then the end, or the clock opened further.
    fn go_on(&mut self) -> Result<Flow> {
        self.answer_located()?;
        if self.clock.finished() {
            return Ok(Flow::Stop);
        }
        self.advance_clock()?;
        Ok(Flow::Continue)
    }

    /// Publish `c` on the control service, then count it on the control board (before any
    /// wake-up or fence that follows: see `msgs::board::ControlGate`).
    fn send_control(&self, c: &Control) -> Result<()> {
        self.ports.control.send(self.bus.run, c)?;
        self.ports.control_gate.sent();
        Ok(())
    }

    /// Publish `c` on the control service and wake its audience.
    fn broadcast(&self, c: Control, to: Audience) -> Result<()> {
        self.send_control(&c)?;
        match to {
            Audience::Tiles => self.ports.tile_events.iter().for_each(ipc::notify),
            // The UAVs first: their tiles wake for their queries anyway, and 164
            // notifications take a millisecond or more, during which the tiles woken first
            // would take the CPUs from the orchestrator.
            Audience::All => self.ports.uav_events.iter().chain(&self.ports.tile_events).for_each(ipc::notify),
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
            let expect = self.recovery.expects(h.role, h.pid);
            match self.handshake.on_hello(&h, expect, Instant::now()) {
                Answer::Refuse(why) => {
                    self.tally.dropped += 1;
                    match why {
                        Refusal::WrongToken => warn!(role = ?h.role, pid = h.pid, "hello without this run's token ignored"),
                        Refusal::Taken => warn!(role = %role_name(h.role), pid = h.pid, "a second agent for a role that has one; ignored"),
                        Refusal::ReadyWithoutHello => {
                            warn!(role = %role_name(h.role), pid = h.pid, "ready from an agent that did not say hello")
                        }
                    }
                }
                Answer::Start => self.respond(&active, &self.run_cfg)?,
                Answer::Stranger => {
                    self.respond(&active, &self.run_cfg)?;
                    self.tally.dropped += 1;
                    warn!(role = ?h.role, "hello from an agent this run does not have");
                }
                Answer::Ready => {}
                Answer::Replacement => {
                    let cfg = self.recovery.replacement_config(h.role);
                    write_agents(&self.o.out, self.handshake.agents())?;
                    self.respond(&active, &cfg)?;
                }
                Answer::ReplacementReady => self.recovery.replacement_ready(h.role),
                Answer::Restarting(k) => {
                    self.recovery.uav_said_hello(k, h.pid);
                    self.waiting.insert(k, active);
                    write_agents(&self.o.out, self.handshake.agents())?;
                }
                Answer::Again(k) => self.respond(&active, self.recovery.resumed_config(k))?,
            }
        }
        Ok(())
    }

    /// Every agent is ready: the clock starts, so no message is sent before its receivers exist.
    fn start_clock(&mut self) -> Result<()> {
        write_agents(&self.o.out, self.handshake.agents())?;
        let until = self.clock.start(Instant::now());
        self.broadcast(Control::RunUntil(until), Audience::All)?;
        self.handshake.complete();
        // the CPU the start-up took, left out of the run's CPU a step
        self.cpu_at_clock = self.handshake.agents().values().filter_map(|pid| Some((*pid, ipc::cpu_of(*pid)?))).collect();
        self.cpu_begin = ipc::cpu_of_self();
        self.machine_at_clock = ipc::MachineCpu::now();
        let (agents, ms) = (self.handshake.roles().len(), self.begin.elapsed().as_millis() as u64);
        info!(agents, ms, "start-up: every agent ready; clock started");
        Ok(())
    }

    /// Step reports (and `Located` answers, and the gateways' figures).
    fn on_reports(&mut self) -> Result<()> {
        let mut got: Vec<Result<ToOrchestrator, _>> = Vec::new();
        self.ports.reports.drain(self.bus.run, &mut got)?;
        for r in got {
            match r {
                Ok(ToOrchestrator::Located { uav, step, state }) => self.recovery.on_located(uav, step, state),
                Ok(ToOrchestrator::Gateway(g)) => {
                    self.tally.gateways.insert(g.host, g);
                }
                Ok(ToOrchestrator::Step { epoch, .. }) if !self.recovery.fresh(epoch) => self.tally.stale += 1,
                Ok(ToOrchestrator::Step { report, .. }) => {
                    let (step, tile) = (report.step, report.tile);
                    match self.clock.on_report(*report) {
                        Report::Pending => {}
                        Report::Stale => self.tally.stale += 1,
                        Report::Duplicate => {
                            self.tally.dropped += 1;
                            warn!(step, %tile, "duplicate report dropped");
                        }
                        Report::Unexpected => {
                            self.tally.dropped += 1;
                            warn!(step, %tile, "report for no pending step dropped");
                        }
                    }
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
        while let Some((step, mut v)) = self.clock.take_complete(Instant::now()) {
            self.recovery.keep_checkpoints(&mut v);
            self.tally.on_step(&v);
            self.view.note_reports(&v);
            let record = merge(step, v, &self.o.tiling, &self.o.scenario);
            self.rec.step(&record)?;
            let (agents, busy, lost) = (self.handshake.agents(), self.recovery.busy(), self.recovery.lost());
            self.view.publish_step(&record, self.recovery.checkpoints(), agents, &busy, lost);
            self.status.update(step);
            self.chaos_kill(step);
            if self.clock.next().is_multiple_of(64) {
                self.pb.set_position(self.clock.next() as u64);
            }
        }
        Ok(())
    }

    /// `--chaos-every N`: SIGKILL the child [`Chaos`] picks after step `recorded`.
    fn chaos_kill(&mut self, recorded: u32) {
        let Some(i) = self.chaos.victim(recorded, self.recovery.calm(), self.children.list.len()) else { return };
        if let Some((role, c)) = self.children.list.get_mut(i) {
            info!(victim = %role_name(*role), pid = c.id(), step = recorded, "chaos: SIGKILL");
            let _ = c.kill();
            self.tally.chaos_kills += 1;
            self.tally.killed_at = Some(Instant::now());
        }
    }

    /// Restarting UAVs: answer the replacement's hello once a place agent has said where
    /// it resumes.
    fn answer_located(&mut self) -> Result<()> {
        for r in self.recovery.answer_located() {
            if let Some(active) = self.waiting.remove(&r.uav) {
                self.respond(&active, &r.config)?;
            }
            let ms = r.died.elapsed().as_secs_f64() * 1e3;
            self.tally.recoveries.push(ms);
            let resume_step = r.config.resume.map_or(0, |(step, _)| step);
            let event = Fault::AgentRestarted { pid: Some(r.pid), recovery_ms: ms, resume_step, step: self.clock.next() };
            self.rec.note_event(&FaultLine { agent: role_label(Role::Uav(r.uav)), epoch: None, event })?;
            info!(uav = r.uav, resume_step, ms, "uav restarted");
            self.tell_recovery(Role::Uav(r.uav), r.pid, ms);
        }
        Ok(())
    }

    /// Once every replacement is ready, everyone rolls back to the last recorded step;
    /// whether they did.
    fn finish_recovery(&mut self) -> Result<bool> {
        let Some(done) = self.recovery.finish() else { return Ok(false) };
        self.broadcast(Control::Rollback { epoch: done.epoch, step: done.frozen }, Audience::All)?;
        // A replacement knows the clock only from what it receives: the control history (one
        // sample) may hold a `Locate` by now, so say it again. (A UAV restarting meanwhile is
        // answered now that the roll-back is published.)
        self.broadcast(Control::RunUntil(self.clock.published()), Audience::Tiles)?;
        for (role, died) in done.replaced {
            let ms = died.elapsed().as_secs_f64() * 1e3;
            self.tally.recoveries.push(ms);
            let event = Fault::AgentRestarted {
                pid: self.handshake.pid(role),
                recovery_ms: ms,
                resume_step: done.frozen + 1,
                step: self.clock.next(),
            };
            self.rec.note_event(&FaultLine { agent: role_label(role), epoch: Some(done.epoch), event })?;
            info!(agent = %role_name(role), epoch = done.epoch, step = done.frozen, ms, "replaced; rolled back");
            self.tell_recovery(role, self.handshake.pid(role).unwrap_or(0), ms);
        }
        self.clock.progress(Instant::now());
        Ok(true)
    }

    /// Open the clock further: publish it, and wake the tiles that wait for it.
    fn advance_clock(&mut self) -> Result<()> {
        let Some(a) = self.clock.advance() else { return Ok(()) };
        self.send_control(&Control::RunUntil(a.until))?;
        // Wake only the tiles that have reached the old limit: a tile reads the clock
        // after it publishes its report (with a fence between), and we read the reports
        // after publishing the clock, so a tile we do not see at the limit sees the new
        // one itself when it gets there.
        std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
        self.on_reports()?;
        for i in self.clock.tiles_at(a.old) {
            ipc::notify(&self.ports.tile_events[i]);
        }
        Ok(())
    }

    /// Supervision, on every tick: deaths, replacements that wait for their cleanup, the
    /// clock said again, a handshake that does not complete, a run that makes no progress;
    /// then every agent's health for the live view.
    fn supervise(&mut self) -> Result<()> {
        while let Some((role, pid, status)) = self.next_death() {
            self.on_death(role, pid, status)?;
        }
        self.replace_deferred()?;
        // While UAVs are being restarted (or wait for their cleanup), the swarm waits for
        // them: the clock is said again once a second, so that a UAV whose query waits counts
        // that as the run going on, not as a lost window (its query timeout counts from the
        // last clock message). The UAVs read it on their ticks; nothing is woken for it.
        if let Some(until) = self.clock.repeat(self.recovery.uavs_waiting(), Instant::now()) {
            self.send_control(&Control::RunUntil(until))?;
        }
        let now = Instant::now();
        if let Some(missing) = self.handshake.timed_out(now) {
            let missing: Vec<String> = missing.into_iter().map(role_name).collect();
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!(
                "the start-up made no progress for {:?} ({} of {} agents ready); not ready: {}",
                self.handshake.timeout(),
                self.handshake.ready_count(),
                self.handshake.roles().len(),
                missing.join(", ")
            );
        }
        if let Some(missing) = self.clock.stalled(now) {
            let missing: Vec<String> = missing.iter().map(|t| t.to_string()).collect();
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!(
                "no progress for {:?} at step {}: no report yet from tiles {}",
                self.clock.stall_timeout(),
                self.clock.next(),
                missing.join(", ")
            );
        }
        let (agents, busy, lost) = (self.handshake.agents(), self.recovery.busy(), self.recovery.lost());
        self.view.publish_health(self.clock.next() - 1, agents, &busy, lost);
        self.status.update(self.clock.next() - 1);
        Ok(())
    }

    /// A child that exited, or (agents started by a launch script) an agent whose process
    /// is gone or a zombie its launcher has not reaped yet.
    fn next_death(&mut self) -> Option<(Role, u32, String)> {
        if let Some((r, p, st)) = self.children.first_exited() {
            return Some((r, p, st.to_string()));
        }
        if self.o.multi.spawn {
            return None;
        }
        (self.handshake.agents().iter())
            .filter(|(role, _)| !self.children.list.iter().any(|(r, _)| r == *role))
            .filter(|(role, _)| self.recovery.watches(**role))
            // gone, or a zombie nobody has reaped yet
            .find(|(_, pid)| !ipc::process_alive(**pid))
            .map(|(r, p)| (*r, *p, "gone".to_string()))
    }

    fn on_death(&mut self, role: Role, pid: u32, status: String) -> Result<()> {
        if let Some(k) = self.tally.killed_at.take() {
            self.tally.detections.push(k.elapsed().as_secs_f64() * 1e3);
        }
        let step = self.clock.next();
        if let Err(times) = self.recovery.count_death(role, step) {
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!(
                "{} died {times} times at step {step} (last: pid {pid}, {status}); giving up; the run folder holds steps 1..{}",
                role_name(role),
                step - 1
            );
        }
        // What the dead node left (ports in every service it used) goes before a replacement
        // opens the same services (no process scans for dead nodes itself): by a cleanup
        // round that starts after the death. The supervisor waits for it a little; a slow
        // round (dozens of dead nodes on a loaded machine) is waited for on the ticks, and the
        // replacement starts when it is back ([`Supervisor::replace_deferred`]).
        let (round, died) = (self.cleanup.want(), Instant::now());
        let death = Death { role, pid, status, died, step };
        if !self.recovery.deferring() && self.cleanup.wait(round, CLEANUP_WAIT) {
            self.note_cleanups();
            return self.replace(death);
        }
        info!(agent = %role_name(role), round, "the dead-node cleanup is still running; the replacement waits for it");
        self.recovery.defer(death, round);
        Ok(())
    }

    /// Start the replacements whose cleanup round came back, in the order their agents died
    /// (or, after [`CLEANUP_GIVE_UP`], without it). While some wait, neither the start-up
    /// nor the run is stalled.
    fn replace_deferred(&mut self) -> Result<()> {
        if !self.recovery.deferring() {
            return Ok(());
        }
        self.cleanup.poll();
        self.note_cleanups();
        let now = Instant::now();
        self.handshake.progress(now);
        self.clock.progress(now);
        let cleanup = &self.cleanup;
        for (death, cleaned) in self.recovery.due(now, |round| cleanup.done(round)) {
            if !cleaned {
                warn!(agent = %role_name(death.role), limit = ?CLEANUP_GIVE_UP, "the dead-node cleanup did not come back; replacing without it");
            }
            self.replace(death)?;
        }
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

    /// The one line a recovered death gets on the terminal: what died, when and how, its
    /// replacement and the recovery time (a kill the user asked for reads as this alone).
    fn tell_recovery(&mut self, role: Role, new_pid: u32, ms: f64) {
        let Some((pid, status, step)) = self.deaths.remove(&role) else { return };
        let line = format!(
            "{} (pid {pid}) died at step {step} ({status}); replaced by pid {new_pid}, the run resumed after {ms:.0} ms",
            role_name(role)
        );
        self.pb.suspend(|| eprintln!("{line}"));
    }

    /// Replace (or, for good, lose) an agent that died, once what it left is gone, as
    /// [`Recovery::replace`] says.
    fn replace(&mut self, death: Death) -> Result<()> {
        let decision = self.recovery.replace(&death, self.clock.started().is_some(), Instant::now());
        let Death { role, pid, status, step, .. } = death;
        let died = |status| FaultLine { agent: role_label(role), epoch: None, event: Fault::AgentDied { pid, status, step } };
        match decision {
            Replacement::Again => {
                self.handshake.forget(role);
                warn!(agent = %role_name(role), pid, %status, "agent died before the run started; starting it again");
                let event = Fault::AgentDied { pid, status, step: 0 };
                self.rec.note_event(&FaultLine { agent: role_label(role), epoch: None, event })?;
                self.children.spawn(role, self.launcher.cmd(role)?)?;
                Ok(())
            }
            Replacement::RestartUav(k) => {
                died_quietly(&status, || format!("uav {k} (pid {pid}) died ({status}); restarting it"));
                self.deaths.insert(role, (pid, status.clone(), step));
                self.rec.note_event(&died(status))?;
                // a hello of a replacement that died too is answered by nobody
                self.waiting.remove(&k);
                self.children.spawn(role, self.launcher.cmd(role)?)?;
                self.broadcast(Control::Locate(k), Audience::Tiles)
            }
            Replacement::LoseUav(k) => {
                warn!(uav = k, pid, %status, "uav died; the swarm carries on without it");
                let event = Fault::AgentLost { pid, status, step };
                self.rec.note_event(&FaultLine { agent: role_label(role), epoch: None, event })?;
                self.broadcast(Control::Lost(k), Audience::Tiles)
            }
            Replacement::Replace { roll_back, .. } => {
                died_quietly(&status, || format!("{} (pid {pid}) died ({status}); replacing it", role_name(role)));
                self.deaths.insert(role, (pid, status.clone(), step));
                self.rec.note_event(&died(status))?;
                if roll_back {
                    self.clock.roll_back();
                }
                self.children.spawn(role, self.launcher.cmd(role)?)?;
                Ok(())
            }
            Replacement::GiveUp { before_start: true } => {
                let _ = self.broadcast(Control::Shutdown, Audience::All);
                bail!("{} (pid {pid}) exited with {status} before the run started", role_name(role))
            }
            Replacement::GiveUp { before_start: false } => {
                let _ = self.broadcast(Control::Shutdown, Audience::All);
                bail!("{} (pid {pid}) exited with {status} at step {step}; the run folder holds steps 1..{}", role_name(role), step - 1)
            }
        }
    }

    /// The last step is recorded: read the agents' figures while they live, end them, write
    /// `summary.json`.
    fn finish(self) -> Result<schema::Summary> {
        let shm = self.o.namespace.shm_usage();
        let census = self.o.namespace.census();
        let hello = self.handshake.agents();
        let stats: HashMap<Role, (u64, u64)> = hello.iter().filter_map(|(role, pid)| Some((*role, proc_stats(*pid)?))).collect();
        let cpu: HashMap<Role, f64> = hello.iter().filter_map(|(role, pid)| Some((*role, ipc::cpu_of(*pid)?))).collect();
        // since the clock started (a replacement started later: all of it)
        let since_clock = |kind: fn(&Role) -> bool| -> f64 {
            hello
                .iter()
                .filter(|(r, _)| kind(r))
                .filter_map(|(r, pid)| Some(cpu.get(r)? - self.cpu_at_clock.get(pid).copied().unwrap_or(0.0)))
                .sum()
        };
        let steal = ipc::MachineCpu::now().zip(self.machine_at_clock).and_then(|(now, then)| now.steal_since(&then));
        let kinds =
            (ipc::cpu_of_self() - self.cpu_begin, since_clock(|r| matches!(r, Role::Place(_))), since_clock(|r| matches!(r, Role::Uav(_))));
        let scheds: HashMap<Role, msgs::Sched> = hello.iter().filter_map(|(role, pid)| Some((*role, ipc::sched_of(*pid)?))).collect();
        self.broadcast(Control::Shutdown, Audience::All)?;
        self.pb.finish_and_clear();
        let o = self.o;
        let agents: Vec<schema::AgentStats> = hello
            .iter()
            .map(|(role, pid)| {
                let s = stats.get(role);
                schema::AgentStats {
                    context_switches: s.map(|s| s.1),
                    cpu_ms: cpu.get(role).map(|c| (c * 1e3).round() as u64),
                    peak_rss_kib: s.map(|s| s.0),
                    pid: *pid,
                    role: role_name(*role),
                    sched: scheds.get(role).map(|p| p.name().to_string()),
                }
            })
            .collect();
        let started = self.clock.started();
        let end = tally::End {
            steps: o.steps,
            tiles: self.clock.tiles().len(),
            tiling: format!("{}x{}", o.tiles_spec.0, o.tiles_spec.1),
            processes: (self.handshake.roles().len() + 1) as u32,
            agents,
            switches: stats.values().map(|s| s.1).sum(),
            cpu: kinds,
            steal,
            wakeups: self.stats.wakeups,
            healed: self.stats.healed + self.ports.heals.sum(),
            lost: self.recovery.lost(),
            hosts: self.launcher.plan.as_ref().map(|p| p.hosts()),
            checkpoints: o.multi.restart_places,
            sched: o.multi.sched.name().to_string(),
            setup_s: started.map(|s| (s - self.begin).as_secs_f64()),
            wall_clock_s: started.map(|s| s.elapsed().as_secs_f64()).unwrap_or(0.0),
            census: (census.services, census.ports, census.connections),
            shm,
        };
        let runtime = self.tally.runtime(end);
        self.rec.finish(schema::Runtime::MultiProcess(runtime))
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
fn router_endpoint(h: &HostOptions) -> Result<String> {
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

/// A death by a signal (a kill) or of an agent that is simply gone is told once it is
/// recovered from ([`Supervisor::tell_recovery`]); any other exit (a crash) is a warning now.
fn died_quietly(status: &str, what: impl FnOnce() -> String) {
    if status.contains("signal") || status == "gone" {
        tracing::debug!("{}", what());
    } else {
        warn!("{}", what());
    }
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
