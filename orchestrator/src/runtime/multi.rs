//! The multi-process run: one OS process per place agent and per UAV, over iceoryx2.
//!
//! The orchestrator keeps the step clock (`Control::RunUntil`, a window of `lookahead` steps
//! ahead of the last recorded step), hands every agent the run configuration, merges the
//! place agents' step reports into the run folder, and supervises: an agent that exits
//! early, a handshake that does not complete, or a step that makes no progress ends the run
//! with an error that names the agent. It never computes pheromones or decisions.

use crate::runtime::config::RunOptions;
use crate::runtime::record::{merge, prepare_dir, Recorder};
use crate::runtime::run::progress_bar;
use crate::runtime::world::start_states;
use anyhow::{anyhow, bail, Context, Result};
use msgs::ipc::{self, Bus, Kind, Limits, Notifier};
use msgs::{service, Control, Hello, Role, RunConfig, StepReport, TileId, ToOrchestrator};
use serde_json::json;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Children started by this process; all of them are killed and reaped on drop, so no
/// failure path leaves an agent behind.
#[derive(Default)]
pub struct Children {
    pub list: Vec<(Role, Child)>,
}

impl Children {
    pub fn spawn(&mut self, role: Role, mut cmd: Command) -> Result<u32> {
        let child = cmd.spawn().with_context(|| format!("starting {} ({:?})", role_name(role), cmd.get_program()))?;
        let pid = child.id();
        self.list.push((role, child));
        Ok(pid)
    }

    /// The first child that has exited, with its status; it is removed from the list.
    pub fn first_exited(&mut self) -> Option<(Role, u32, std::process::ExitStatus)> {
        for i in 0..self.list.len() {
            if let Ok(Some(st)) = self.list[i].1.try_wait() {
                let (role, c) = self.list.remove(i);
                return Some((role, c.id(), st));
            }
        }
        None
    }

    /// Wait up to `grace` for every child to exit, then kill the rest. Reaps all.
    pub fn finish(&mut self, grace: Duration) {
        let deadline = Instant::now() + grace;
        for (_, c) in &mut self.list {
            loop {
                match c.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(10)),
                    _ => {
                        let _ = c.kill();
                        let _ = c.wait();
                        break;
                    }
                }
            }
        }
        self.list.clear();
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        for (_, c) in &mut self.list {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

pub fn role_name(r: Role) -> String {
    match r {
        Role::Place(t) => format!("place agent {t}"),
        Role::Uav(k) => format!("uav {k}"),
    }
}

/// Where the agent binaries are: `--bin-dir`, else beside this executable.
fn bin_dir(o: &RunOptions) -> Result<PathBuf> {
    if let Some(d) = &o.bin_dir {
        return Ok(d.clone());
    }
    let exe = std::env::current_exe().context("locating the orchestrator executable")?;
    let dir = exe.parent().ok_or_else(|| anyhow!("{} has no folder", exe.display()))?;
    // test binaries live in target/<profile>/deps
    if dir.ends_with("deps") {
        return Ok(dir.parent().expect("deps has a parent").to_path_buf());
    }
    Ok(dir.to_path_buf())
}

fn agent_cmd(bin: &Path, name: &str, run: &str, extra: &[String]) -> Result<Command> {
    let path = bin.join(name);
    if !path.exists() {
        bail!("{} not found; build it with `cargo build --release` or pass --bin-dir", path.display());
    }
    let mut c = Command::new(path);
    c.arg("--run").arg(run).args(extra).stdin(Stdio::null());
    Ok(c)
}

/// Whether process `pid` has exited (gone, or a zombie nobody has reaped yet).
fn process_gone(pid: u32) -> bool {
    if !ipc::process_alive(pid) {
        return true;
    }
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| s.rsplit_once(") ").is_some_and(|(_, rest)| rest.starts_with('Z')))
        .unwrap_or(true)
}

/// Peak resident memory (KiB) and context switches of a live process, from /proc.
pub fn proc_stats(pid: u32) -> Option<(u64, u64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field =
        |k: &str| s.lines().find(|l| l.starts_with(k)).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse::<u64>().ok());
    Some((field("VmHWM:")?, field("voluntary_ctxt_switches:")? + field("nonvoluntary_ctxt_switches:").unwrap_or(0)))
}

/// Options only the multi-process run has.
#[derive(Debug, Clone)]
pub struct MultiOptions {
    /// Start the agents here (false: a launch script starts them).
    pub spawn: bool,
    /// How long the agents may take to say hello.
    pub handshake_timeout: Duration,
    /// How long a step may make no progress before the run is aborted.
    pub stall_timeout: Duration,
    /// Restart a UAV that dies (at its last cell and heading; the run stays identical);
    /// otherwise the swarm carries on without it and the run records when it was lost.
    pub respawn_uavs: bool,
    /// Keep a copy of every place agent's state and restart one that dies (the run rolls
    /// back to the last recorded step and stays identical).
    pub restart_places: bool,
    /// Fault injection: SIGKILL one agent (place or UAV, chosen by `chaos_seed`) every
    /// `chaos_every` recorded steps (0 = never).
    pub chaos_every: u32,
    pub chaos_seed: u64,
}

/// A place agent being replaced.
struct PlaceRestart {
    died: Instant,
    ready: bool,
}

/// A UAV being restarted.
struct Restart {
    died: Instant,
    /// The replacement's hello, answered once the UAV is located.
    hello: Option<ipc::Active>,
    located: Option<(u32, msgs::UavState)>,
    /// When `Locate` was last published for it (asked again every second until answered).
    asked: Instant,
}

impl Default for MultiOptions {
    fn default() -> Self {
        MultiOptions {
            spawn: true,
            handshake_timeout: Duration::from_secs(20),
            stall_timeout: Duration::from_secs(30),
            respawn_uavs: true,
            restart_places: true,
            chaos_every: 0,
            chaos_seed: 1,
        }
    }
}

pub fn run_multi_process(o: &RunOptions, m: &MultiOptions) -> Result<serde_json::Value> {
    prepare_dir(&o.out, o.force)?;
    let mut children = Children::default();
    let result = orchestrate(o, m, &mut children);
    // Whatever happened: end every agent, then remove the run's shared-memory files.
    children.finish(Duration::from_secs(5));
    drop(children);
    let removed = ipc::remove_run_files(&o.run_name);
    info!(removed, run = %o.run_name, "removed the run's iceoryx2 files");
    result
}

fn orchestrate(o: &RunOptions, m: &MultiOptions, children: &mut Children) -> Result<serde_json::Value> {
    let tiles: Vec<TileId> = o.tiling.tiles().collect();
    let n_uavs = o.scenario.n_uavs();
    let mut bus = Bus::new(&o.run_name, "orchestrator").with_context(|| format!("creating the node of run {}", o.run_name))?;
    bus.limits = Some(Limits::for_run(tiles.len(), n_uavs, o.lookahead));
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
    };
    let cp_len = tiles.iter().map(|&t| msgs::bounds::step_report(&o.scenario, &o.tiling, t)).max().unwrap_or(0);
    let config_server = bus.config_server(msgs::bounds::run_config(&run_cfg, cp_len)).context("creating the config service")?;
    let control = bus.publisher(&service::control(), Kind::Control, msgs::bounds::control()).context("control publisher")?;
    let reports = bus.subscriber(&service::reports(), Kind::Reports).context("reports subscriber")?;
    let listener = bus.listener(&service::orchestrator_event()).context("orchestrator listener")?;
    let tile_events: Vec<Notifier> =
        tiles.iter().map(|&t| bus.notifier(&service::tile_event(t))).collect::<Result<_, _>>().context("tile notifiers")?;
    let uav_events: Vec<Notifier> =
        (0..n_uavs as u16).map(|k| bus.notifier(&service::uav_event(k))).collect::<Result<_, _>>().context("uav notifiers")?;

    let mut roles: Vec<Role> = tiles.iter().map(|&t| Role::Place(t)).collect();
    roles.extend((0..n_uavs as u16).map(Role::Uav));
    // Replacements are started from here even when a launch script started the originals.
    let bin = Some(bin_dir(o)?);
    if let (true, Some(bin)) = (m.spawn, &bin) {
        for &t in &tiles {
            children
                .spawn(Role::Place(t), agent_cmd(bin, "place-agent", &o.run_name, &["--tile".into(), format!("{},{}", t.tx, t.ty)])?)?;
        }
        for k in 0..n_uavs {
            children.spawn(Role::Uav(k as u16), agent_cmd(bin, "uav-agent", &o.run_name, &["--id".into(), k.to_string()])?)?;
        }
    }

    let mut rec = Recorder::create(&o.out, &o.scenario, &start_states(&o.scenario))?;
    rec.plan_loss(o.lose_at, &o.lose_uavs);
    let mut view = crate::runtime::view::ViewPublisher::new(&bus, o, &roles);
    use msgs::ipc::iceoryx2::prelude::WaitSetBuilder;
    let ws = WaitSetBuilder::new().create::<ipc::Svc>().map_err(|e| anyhow!("waitset: {e:?}"))?;
    let guard = ws.attach_notification(&listener).map_err(|e| anyhow!("waitset attach: {e:?}"))?;
    let tick = ws.attach_interval(Duration::from_millis(100)).map_err(|e| anyhow!("waitset interval: {e:?}"))?;

    let mut hello: BTreeMap<Role, u32> = BTreeMap::new();
    let mut restarting: BTreeMap<u16, Restart> = BTreeMap::new();
    let mut replacing: BTreeMap<TileId, PlaceRestart> = BTreeMap::new();
    let mut checkpoints: HashMap<TileId, msgs::TileCheckpoint> = HashMap::new();
    let mut epoch = 0u32;
    let mut frozen = 0u32;
    let mut stale = 0u64;
    let mut lost: std::collections::BTreeSet<u16> = Default::default();
    let mut chaos_state = m.chaos_seed ^ 0x9e37_79b9_7f4a_7c15;
    let mut chaos_kills = 0u32;
    // when the last chaos kill was sent, and how long each death took to be noticed
    let mut killed_at: Option<Instant> = None;
    let mut detections: Vec<f64> = Vec::new();
    let mut recoveries: Vec<f64> = Vec::new();
    let mut ready: std::collections::BTreeSet<Role> = Default::default();
    let mut started: Option<Instant> = None;
    let begin = Instant::now();
    let mut pending: BTreeMap<u32, Vec<StepReport>> = BTreeMap::new();
    let mut next = 1u32;
    let mut published = 0u32;
    let (mut dropped, mut agent_dropped, mut messages) = (0u32, 0u32, 0u64);
    let mut last_progress = Instant::now();
    let mut stats: HashMap<Role, (u64, u64)> = HashMap::new();
    let shm_peak;
    let pb = progress_bar(o.progress, o.steps);
    let mut dumps = o.dump_steps.clone();
    dumps.reverse();
    let by_tile: HashMap<TileId, usize> = tiles.iter().enumerate().map(|(i, t)| (*t, i)).collect();

    loop {
        // Hello: hand out the configuration.
        while let Some(active) = config_server.receive().map_err(|e| anyhow!("config service: {e:?}"))? {
            match msgs::decode::<Hello>(bus.run, active.payload()) {
                Ok(Hello { role: Role::Place(t), pid, ready }) if replacing.contains_key(&t) => {
                    if ready {
                        replacing.get_mut(&t).expect("checked").ready = true;
                    } else {
                        hello.insert(Role::Place(t), pid);
                        write_agents(&o.out, &hello)?;
                        let cfg = RunConfig { epoch, tile_resume: (frozen > 0).then(|| checkpoints[&t].clone()), ..run_cfg.clone() };
                        ipc::respond(&active, bus.run, &cfg, "config")?;
                    }
                }
                Ok(h) if roles.contains(&h.role) && h.ready => {
                    if hello.get(&h.role) == Some(&h.pid) {
                        ready.insert(h.role);
                    } else {
                        dropped += 1;
                        warn!(role = %role_name(h.role), pid = h.pid, "ready from an agent that did not say hello");
                    }
                }
                Ok(Hello { role: Role::Uav(k), pid, .. }) if restarting.contains_key(&k) => {
                    let r = restarting.get_mut(&k).expect("checked");
                    hello.insert(Role::Uav(k), pid);
                    r.hello = Some(active);
                    write_agents(&o.out, &hello)?;
                }
                Ok(h) if roles.contains(&h.role) => {
                    ipc::respond(&active, bus.run, &run_cfg, "config")?;
                    if let Some(old) = hello.insert(h.role, h.pid) {
                        warn!(role = %role_name(h.role), old, new = h.pid, "agent said hello twice");
                    }
                }
                Ok(h) => {
                    // Answer anyway: the agent checks its role against the run and exits
                    // with an error that says why.
                    ipc::respond(&active, bus.run, &run_cfg, "config")?;
                    dropped += 1;
                    warn!(role = ?h.role, "hello from an agent this run does not have");
                }
                Err(e) => {
                    dropped += 1;
                    warn!(%e, "dropped a hello");
                }
            }
        }
        if started.is_none() && ready.len() == roles.len() {
            write_agents(&o.out, &hello)?;
            published = o.steps.min(o.lookahead);
            ipc::publish(&control, bus.run, &Control::RunUntil(published), "control")?;
            tile_events.iter().chain(&uav_events).for_each(ipc::notify);
            started = Some(Instant::now());
            last_progress = Instant::now();
            info!(agents = roles.len(), "all agents ready; clock started");
        }

        // Reports: merge complete steps into the run folder.
        let mut got: Vec<Result<ToOrchestrator, _>> = Vec::new();
        ipc::drain(&reports, bus.run, &mut got)?;
        for r in got {
            match r {
                Ok(ToOrchestrator::Located { uav, step, state }) => {
                    if let Some(r) = restarting.get_mut(&uav) {
                        r.located = Some((step, state));
                    }
                }
                Ok(ToOrchestrator::Step { epoch: e, .. }) if e != epoch || !replacing.is_empty() => stale += 1,
                Ok(ToOrchestrator::Step { report: r, .. }) if r.step >= next && r.step <= o.steps && by_tile.contains_key(&r.tile) => {
                    let v = pending.entry(r.step).or_default();
                    if v.iter().any(|x| x.tile == r.tile) {
                        dropped += 1;
                        warn!(step = r.step, tile = %r.tile, "duplicate report dropped");
                    } else {
                        v.push(*r);
                    }
                }
                Ok(ToOrchestrator::Step { report: r, .. }) => {
                    dropped += 1;
                    warn!(step = r.step, tile = %r.tile, "report for no pending step dropped");
                }
                Err(e) => {
                    dropped += 1;
                    warn!(%e, "dropped a report");
                }
            }
        }
        while pending.get(&next).is_some_and(|v| v.len() == tiles.len()) {
            let mut v = pending.remove(&next).expect("checked");
            for r in &mut v {
                if let Some(cp) = r.checkpoint.take() {
                    checkpoints.insert(r.tile, cp);
                }
            }
            v.sort_by_key(|r| by_tile[&r.tile]);
            agent_dropped = v.iter().map(|r| r.dropped).sum();
            messages = v.iter().map(|r| r.messages).sum();
            let dump = dumps.last() == Some(&next);
            if dump {
                dumps.pop();
            }
            let rec_step = merge(next, v, &o.tiling, &o.scenario);
            rec.step(&rec_step)?;
            view.publish_step(&rec_step, &checkpoints, &hello, &crate::runtime::view::busy(&restarting, &replacing), &lost);
            if m.chaos_every > 0 && next.is_multiple_of(m.chaos_every) && next < o.steps && replacing.is_empty() && restarting.is_empty() {
                chaos_state = chaos_state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let i = ((chaos_state >> 33) as usize) % children.list.len().max(1);
                if let Some((role, c)) = children.list.get_mut(i) {
                    info!(victim = %role_name(*role), pid = c.id(), step = next, "chaos: SIGKILL");
                    let _ = c.kill();
                    chaos_kills += 1;
                    killed_at = Some(Instant::now());
                }
            }
            next += 1;
            last_progress = Instant::now();
            if next.is_multiple_of(64) {
                pb.set_position(next as u64);
            }
        }
        // Restarting UAVs: answer the replacement once a place agent has said where it is.
        // A place agent always knows where a UAV is (the one that expects its next query, also
        // after the last step); a `Locate` lost to a full control buffer is asked again.
        for (k, r) in restarting.iter_mut().filter(|(_, r)| r.located.is_none() && r.asked.elapsed() > Duration::from_secs(1)) {
            ipc::publish(&control, bus.run, &Control::Locate(*k), "control")?;
            tile_events.iter().for_each(ipc::notify);
            r.asked = Instant::now();
        }
        let ready_restarts: Vec<u16> =
            restarting.iter().filter(|(_, r)| r.hello.is_some() && r.located.is_some()).map(|(k, _)| *k).collect();
        for k in ready_restarts {
            let r = restarting.remove(&k).expect("listed");
            let resume = r.located.expect("filtered");
            let cfg = RunConfig { resume: Some(resume), epoch, ..run_cfg.clone() };
            ipc::respond(r.hello.as_ref().expect("checked"), bus.run, &cfg, "config")?;
            let ms = r.died.elapsed().as_secs_f64() * 1e3;
            recoveries.push(ms);
            rec.note_event(&json!({"step": next, "event": "agent_restarted", "agent": format!("uav {k}"), "pid": hello.get(&Role::Uav(k)), "resume_step": resume.0, "recovery_ms": ms}))?;
            info!(uav = k, resume_step = resume.0, ms, "uav restarted");
        }

        // Replaced place agents: once every replacement is ready, everyone rolls back to the
        // last recorded step.
        if !replacing.is_empty() && replacing.values().all(|r| r.ready) {
            ipc::publish(&control, bus.run, &Control::Rollback { epoch, step: frozen }, "control")?;
            tile_events.iter().chain(&uav_events).for_each(ipc::notify);
            for (t, r) in std::mem::take(&mut replacing) {
                let ms = r.died.elapsed().as_secs_f64() * 1e3;
                recoveries.push(ms);
                rec.note_event(&json!({"step": next, "event": "agent_restarted", "agent": format!("place {t}"), "pid": hello.get(&Role::Place(t)), "resume_step": frozen + 1, "epoch": epoch, "recovery_ms": ms}))?;
                info!(tile = %t, epoch, step = frozen, ms, "place agent replaced; rolled back");
            }
            last_progress = Instant::now();
        }

        let done = next > o.steps && replacing.is_empty();
        if done {
            // Read the agents' figures while they are still alive, then end them.
            shm_peak = ipc::shm_usage(&o.run_name);
            for (role, pid) in &hello {
                if let Some(s) = proc_stats(*pid) {
                    stats.insert(*role, s);
                }
            }
            ipc::publish(&control, bus.run, &Control::Shutdown, "control")?;
            tile_events.iter().chain(&uav_events).for_each(ipc::notify);
            break;
        }
        if started.is_some() {
            let want = o.steps.min(next - 1 + o.lookahead);
            if want > published && (want - published >= (o.lookahead / 2).max(1) || want == o.steps) {
                published = want;
                ipc::publish(&control, bus.run, &Control::RunUntil(published), "control")?;
                tile_events.iter().for_each(ipc::notify);
            }
        }

        let wake = ipc::wait_once(&ws, &guard, &tick, &listener)?;
        let ticked = wake == ipc::Wake::Tick;
        if ticked {
            view.publish_health(next - 1, &hello, &crate::runtime::view::busy(&restarting, &replacing), &lost);
        }
        if wake == ipc::Wake::Terminate {
            let _ = ipc::publish(&control, bus.run, &Control::Shutdown, "control");
            tile_events.iter().chain(&uav_events).for_each(ipc::notify);
            bail!("interrupted at step {next}; the run folder holds steps 1..{}", next - 1);
        }
        if ticked {
            // A death: a child that exited, or (agents started by a launch script) an agent
            // whose process is gone or a zombie its launcher has not reaped yet.
            let death = children.first_exited().map(|(r, p, st)| (r, p, st.to_string())).or_else(|| {
                hello
                    .iter()
                    .filter(|(role, _)| !m.spawn && !children.list.iter().any(|(r, _)| r == *role))
                    .filter(|(role, _)| match role {
                        Role::Uav(k) => !restarting.contains_key(k) && !lost.contains(k),
                        Role::Place(t) => !replacing.contains_key(t),
                    })
                    .find(|(_, pid)| process_gone(**pid))
                    .map(|(r, p)| (*r, *p, "gone".to_string()))
            });
            if let Some((role, pid, st)) = death {
                if let Some(k) = killed_at.take() {
                    detections.push(k.elapsed().as_secs_f64() * 1e3);
                }
                // A planned loss (--lose-uavs) is never replaced.
                let respawn = m.respawn_uavs && !matches!(role, Role::Uav(k) if o.lose_uavs.contains(&k));
                if let (Role::Uav(k), true, Some(bin)) = (role, respawn, &bin) {
                    warn!(uav = k, pid, %st, "uav died; restarting it");
                    rec.note_event(
                        &json!({"step": next, "event": "agent_died", "agent": format!("uav {k}"), "pid": pid, "status": st.to_string()}),
                    )?;
                    children.spawn(role, agent_cmd(bin, "uav-agent", &o.run_name, &["--id".into(), k.to_string()])?)?;
                    restarting.insert(k, Restart { died: Instant::now(), hello: None, located: None, asked: Instant::now() });
                    ipc::publish(&control, bus.run, &Control::Locate(k), "control")?;
                    tile_events.iter().for_each(ipc::notify);
                    continue;
                }
                if let (Role::Uav(k), false) = (role, respawn) {
                    warn!(uav = k, pid, %st, "uav died; the swarm carries on without it");
                    rec.note_event(&json!({"step": next, "event": "agent_lost", "agent": format!("uav {k}"), "pid": pid, "status": st}))?;
                    lost.insert(k);
                    ipc::publish(&control, bus.run, &Control::Lost(k), "control")?;
                    tile_events.iter().for_each(ipc::notify);
                    continue;
                }
                if let (Role::Place(t), true, Some(bin)) = (role, m.restart_places, &bin) {
                    warn!(tile = %t, pid, %st, "place agent died; replacing it");
                    rec.note_event(
                        &json!({"step": next, "event": "agent_died", "agent": format!("place {t}"), "pid": pid, "status": st.to_string()}),
                    )?;
                    if replacing.is_empty() {
                        // roll back to the last recorded step; what came after is redone
                        frozen = next - 1;
                        pending.clear();
                    }
                    epoch += 1;
                    let cleaned = bus.cleanup_dead();
                    info!(cleaned, "removed what dead nodes left");
                    children.spawn(role, agent_cmd(bin, "place-agent", &o.run_name, &["--tile".into(), format!("{},{}", t.tx, t.ty)])?)?;
                    replacing.insert(t, PlaceRestart { died: Instant::now(), ready: false });
                    continue;
                }
                let _ = ipc::publish(&control, bus.run, &Control::Shutdown, "control");
                tile_events.iter().chain(&uav_events).for_each(ipc::notify);
                bail!("{} (pid {pid}) exited with {st} at step {next}; the run folder holds steps 1..{}", role_name(role), next - 1);
            }
            if started.is_none() && begin.elapsed() > m.handshake_timeout {
                let missing: Vec<String> = roles.iter().filter(|r| !ready.contains(r)).map(|r| role_name(*r)).collect();
                bail!("agents did not say hello within {:?}: {}", m.handshake_timeout, missing.join(", "));
            }
            if started.is_some() && last_progress.elapsed() > m.stall_timeout {
                let have: Vec<TileId> = pending.get(&next).map(|v| v.iter().map(|r| r.tile).collect()).unwrap_or_default();
                let missing: Vec<String> = tiles.iter().filter(|t| !have.contains(t)).map(|t| t.to_string()).collect();
                let _ = ipc::publish(&control, bus.run, &Control::Shutdown, "control");
                tile_events.iter().chain(&uav_events).for_each(ipc::notify);
                bail!("no progress for {:?} at step {next}: no report yet from tiles {}", m.stall_timeout, missing.join(", "));
            }
        }
    }
    pb.finish_and_clear();
    let secs = started.map(|s| s.elapsed().as_secs_f64()).unwrap_or(0.0);
    let agents: Vec<serde_json::Value> = hello
        .iter()
        .map(|(role, pid)| {
            let s = stats.get(role);
            json!({"role": role_name(*role), "pid": pid, "peak_rss_kib": s.map(|s| s.0), "context_switches": s.map(|s| s.1)})
        })
        .collect();
    let switches: u64 = stats.values().map(|s| s.1).sum();
    rec.finish(json!({
        "mode": "multi-process",
        "tiles": format!("{}x{}", o.tiles_spec.0, o.tiles_spec.1),
        "processes": roles.len() + 1,
        "wall_clock_s": secs,
        "steps_per_s": o.steps as f64 / secs.max(1e-9),
        "dropped_messages": dropped + agent_dropped,
        "restarts": recoveries.len(),
        "stale_reports": stale,
        "chaos_kills": chaos_kills,
        "lost_uavs": lost,
        "detection_ms": detections,
        "checkpoints": m.restart_places,
        "recovery_ms": recoveries,
        "messages_per_step": messages as f64 / o.steps as f64,
        "agent_context_switches_per_step": switches as f64 / o.steps as f64,
        "shm_files": shm_peak.0,
        "shm_bytes": shm_peak.1,
        "shm_mapped_bytes": shm_peak.2,
        "agents": agents,
    }))
}

fn write_agents(dir: &Path, hello: &BTreeMap<Role, u32>) -> Result<()> {
    let v: Vec<serde_json::Value> = hello
        .iter()
        .map(|(role, pid)| match role {
            Role::Place(t) => json!({"kind": "place", "tile": format!("{},{}", t.tx, t.ty), "pid": pid}),
            Role::Uav(k) => json!({"kind": "uav", "id": k, "pid": pid}),
        })
        .collect();
    let all = json!({"orchestrator": std::process::id(), "agents": v});
    // Written aside and renamed, so that a reader (kill-agent.sh, a test) never sees half a file.
    let p = dir.join("agents.json");
    let tmp = dir.join(".agents.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&all)? + "\n").with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &p).with_context(|| format!("renaming {} to {}", tmp.display(), p.display()))
}
