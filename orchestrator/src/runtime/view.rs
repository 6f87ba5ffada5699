//! The orchestrator's side of `orchestrator watch`: after each merged step, and on each
//! supervision tick, a [`msgs::view::ViewFrame`] on `swarm/view` (moves, events, targets
//! found, coverage, every agent's health); when a watcher is connected, at most
//! [`FIELDS_EVERY`] apart, the whole map's fields on `swarm/view/fields`, assembled from the
//! tiles' restart checkpoints of that step (or its dumped fields; none with
//! `--no-checkpoints` outside dump steps).
//!
//! It only reads what the orchestrator already has and never fails the run: the services
//! are lossy (safe overflow, `DiscardData`), a publishing error is logged once and the
//! publisher goes quiet, and nothing here writes to the run folder, so the folder is the
//! same with or without a watcher.

use crate::runtime::config::RunOptions;
use crate::runtime::record::StepRecord;
use msgs::ipc::{self, Bus, Notifier, Publisher};
use msgs::view::{AgentHealth, AgentState, Health, ViewBody, ViewFields, ViewFrame, ViewStep};
use msgs::{service, Role, TileCheckpoint, TileId};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::time::{Duration, Instant};
use tracing::warn;

/// The least time between two field frames.
pub const FIELDS_EVERY: Duration = Duration::from_millis(250);

struct Ports {
    frames: Publisher<ViewFrame>,
    fields: Publisher<ViewFields>,
    wake: Notifier,
}

/// Publishes the view of a multi-process run.
pub struct ViewPublisher {
    ports: Option<Ports>,
    run: u64,
    run_dir: String,
    pid: u32,
    steps: u32,
    roles: Vec<Role>,
    /// Every pid seen per role: restarts = pids - 1.
    pids: BTreeMap<Role, BTreeSet<u32>>,
    free_total: u32,
    scenario: msgs::Scenario,
    tiling: msgs::Tiling,
    /// (when, step) of recent steps, for steps/s.
    pace: crate::runtime::status::Pace,
    last_fields: Option<Instant>,
    watchers: usize,
    plan: msgs::hosts::Plan,
    /// Each tile's counters (cumulative) as of its last merged report.
    counters: HashMap<TileId, (u64, u64)>,
    /// Each tile's rate base (when, messages, wake-ups) and its last rates.
    rates: HashMap<TileId, Rate>,
    /// Resident memory by pid (KiB), and when it was read.
    rss: HashMap<u32, u32>,
    rss_at: Option<Instant>,
}

/// A tile's messages and wake-ups per second, from counters at least [`RATE_SPAN`] apart.
#[derive(Debug, Clone, Copy)]
struct Rate {
    at: Instant,
    messages: u64,
    wakeups: u64,
    per_s: (f32, f32),
}

/// The least time over which a rate is taken, and between two reads of the agents' memory.
const RATE_SPAN: Duration = Duration::from_secs(1);

/// Resident memory of `pid` in KiB (`VmRSS` of `/proc/PID/status`).
fn rss_kib(pid: u32) -> Option<u32> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.min(u64::from(u32::MAX)) as u32)
}

impl ViewPublisher {
    /// Open the view services of `bus`'s run; if they cannot be opened the run goes on
    /// without a view (logged).
    pub fn new(bus: &Bus, o: &RunOptions, roles: &[Role]) -> ViewPublisher {
        let run_dir = std::fs::canonicalize(&o.out).unwrap_or_else(|_| o.out.clone()).display().to_string();
        let (w, h) = (o.scenario.width as usize, o.scenario.height as usize);
        let window = msgs::window_offsets(o.scenario.sd).len();
        let events = o.scenario.n_uavs() * (window + 2) + o.scenario.targets.len() + 1;
        let frame_len = msgs::view::frame_bound(o.scenario.n_uavs(), events, roles.len(), run_dir.len());
        let ports = (|| -> Result<Ports, ipc::IpcError> {
            Ok(Ports {
                frames: bus.view_publisher(&service::view_frames(frame_len))?,
                fields: bus.view_publisher(&service::view_fields(w, h, o.scenario.navigates()))?,
                wake: bus.view_notifier()?,
            })
        })();
        let ports = ports.map_err(|e| warn!(%e, "no view for watchers")).ok();
        let free_total = o.scenario.obstacle_mask().iter().filter(|b| !**b).count() as u32;
        ViewPublisher {
            ports,
            run: bus.run,
            run_dir,
            pid: std::process::id(),
            steps: o.steps,
            roles: roles.to_vec(),
            pids: BTreeMap::new(),
            free_total,
            scenario: o.scenario.clone(),
            tiling: o.tiling.clone(),
            pace: crate::runtime::status::Pace::default(),
            last_fields: None,
            watchers: 0,
            plan: msgs::hosts::Plan::new(o.multi.hosts.hosts, &o.scenario, &o.tiling),
            counters: HashMap::new(),
            rates: HashMap::new(),
            rss: HashMap::new(),
            rss_at: None,
        }
    }

    /// The tiles' counters of a merged step (before [`ViewPublisher::publish_step`]).
    pub fn note_reports(&mut self, v: &[msgs::StepReport]) {
        // only while someone watches: the counters are cumulative, so a rate taken after a
        // pause starts from the first step seen again
        if self.watchers == 0 {
            return;
        }
        for r in v {
            self.counters.insert(r.tile, (r.messages, r.wakeups));
        }
    }

    /// Bring the rates and the memory figures up to date (only while someone watches).
    fn refresh(&mut self, now: Instant, hello: &BTreeMap<Role, u32>) {
        for (&t, &(messages, wakeups)) in &self.counters {
            match self.rates.get_mut(&t) {
                // a replacement starts its counters again
                Some(r) if messages < r.messages || wakeups < r.wakeups => *r = Rate { at: now, messages, wakeups, per_s: (0.0, 0.0) },
                Some(r) if now.duration_since(r.at) >= RATE_SPAN => {
                    let dt = now.duration_since(r.at).as_secs_f64();
                    r.per_s = (((wakeups - r.wakeups) as f64 / dt) as f32, ((messages - r.messages) as f64 / dt) as f32);
                    (r.at, r.messages, r.wakeups) = (now, messages, wakeups);
                }
                Some(_) => {}
                None => {
                    self.rates.insert(t, Rate { at: now, messages, wakeups, per_s: (0.0, 0.0) });
                }
            }
        }
        if self.rss_at.is_none_or(|a| now.duration_since(a) >= RATE_SPAN) {
            self.rss_at = Some(now);
            self.rss = hello.values().filter_map(|&p| Some((p, rss_kib(p)?))).collect();
        }
    }

    fn health(&mut self, step: u32, hello: &BTreeMap<Role, u32>, busy: &[Role], lost: &BTreeSet<u16>) -> Health {
        for (r, p) in hello {
            self.pids.entry(*r).or_default().insert(*p);
        }
        let now = Instant::now();
        let steps_per_s = self.pace.at(now, step);
        if self.watchers > 0 {
            self.refresh(now, hello);
        }
        let agents = self
            .roles
            .iter()
            .map(|r| {
                let pid = hello.get(r).copied().unwrap_or(0);
                let (wakeups_per_s, messages_per_s) = match r {
                    Role::Place(t) => self.rates.get(t).map_or((0.0, 0.0), |x| x.per_s),
                    _ => (0.0, 0.0),
                };
                AgentHealth {
                    role: *r,
                    state: match r {
                        Role::Uav(k) if lost.contains(k) => AgentState::Lost,
                        _ if busy.contains(r) => AgentState::Restarting,
                        _ => AgentState::Alive,
                    },
                    restarts: self.pids.get(r).map_or(0, |p| p.len().saturating_sub(1) as u32),
                    pid,
                    host: match r {
                        Role::Place(t) => self.plan.tile_host(*t),
                        Role::Uav(k) => self.plan.uav_host(*k),
                        Role::Gateway(h) => *h,
                    },
                    wakeups_per_s,
                    messages_per_s,
                    rss_kib: self.rss.get(&pid).copied().unwrap_or(0),
                }
            })
            .collect();
        Health { step, steps_per_s, agents }
    }

    fn send<T: serde::Serialize>(&mut self, which: fn(&Ports) -> &Publisher<T>, body: &T) -> usize {
        let Some(p) = &self.ports else { return 0 };
        match which(p).send(self.run, body) {
            Ok(n) => n,
            Err(e) => {
                warn!(%e, "view publishing failed; no more frames for watchers");
                self.ports = None;
                0
            }
        }
    }

    fn frame(&self, body: ViewBody) -> ViewFrame {
        ViewFrame { run_dir: self.run_dir.clone(), orchestrator_pid: self.pid, steps: self.steps, body }
    }

    /// After a merged step (`rec`, the checkpoints of that step).
    pub fn publish_step(
        &mut self,
        rec: &StepRecord,
        checkpoints: &HashMap<TileId, TileCheckpoint>,
        hello: &BTreeMap<Role, u32>,
        busy: &[Role],
        lost: &BTreeSet<u16>,
    ) {
        if self.ports.is_none() {
            return;
        }
        let health = self.health(rec.step, hello, busy, lost);
        let step = ViewStep {
            step: rec.step,
            moves: rec.moves.clone(),
            events: rec.events.clone(),
            found: rec.found,
            coverage: rec.covered_free as f64 / self.free_total.max(1) as f64,
            health,
        };
        let f = self.frame(ViewBody::Step(step));
        self.watchers = self.send(|p| &p.frames, &f);
        if self.watchers > 0 && self.last_fields.is_none_or(|t| t.elapsed() >= FIELDS_EVERY) {
            if let Some(fields) = self.fields(rec, checkpoints) {
                self.last_fields = Some(Instant::now());
                self.send(|p| &p.fields, &fields);
            }
        }
        if self.watchers > 0 {
            if let Some(p) = &self.ports {
                ipc::notify(&p.wake);
            }
        }
    }

    /// On a supervision tick: health only (shows a death and its restart as they happen).
    pub fn publish_health(&mut self, step: u32, hello: &BTreeMap<Role, u32>, busy: &[Role], lost: &BTreeSet<u16>) {
        if self.ports.is_none() {
            return;
        }
        let h = self.health(step, hello, busy, lost);
        let f = self.frame(ViewBody::Health(h));
        self.watchers = self.send(|p| &p.frames, &f);
        if self.watchers > 0 {
            if let Some(p) = &self.ports {
                ipc::notify(&p.wake);
            }
        }
    }

    /// The whole map's fields after `rec.step`: the dumped ones, else the checkpoints of
    /// that step if every tile's is there.
    fn fields(&self, rec: &StepRecord, checkpoints: &HashMap<TileId, TileCheckpoint>) -> Option<ViewFields> {
        let map = self.scenario.bounds();
        let n = map.area();
        let nav = self.scenario.navigates();
        let mut f = ViewFields {
            step: rec.step,
            width: self.scenario.width as u32,
            height: self.scenario.height as u32,
            target: vec![0.0; n],
            obstacle: vec![0.0; n],
            path: vec![0.0; n],
            nav: if nav { vec![0.0; n] } else { Vec::new() },
        };
        if let Some(all) = &rec.fields {
            for (i, c) in all.iter().enumerate().take(n) {
                f.target[i] = c.tau as f32;
                f.obstacle[i] = c.eps as f32;
                f.path[i] = c.sigma as f32;
                if nav {
                    f.nav[i] = c.nav as f32;
                }
            }
            return Some(f);
        }
        for t in self.tiling.tiles() {
            let cp = checkpoints.get(&t).filter(|cp| cp.step == rec.step)?;
            for (j, c) in self.tiling.rect(t).cells().enumerate() {
                let i = map.index(c);
                f.target[i] = *cp.tau.get(j)? as f32;
                f.obstacle[i] = *cp.eps.get(j)? as f32;
                f.path[i] = *cp.sigma.get(j)? as f32;
                if nav {
                    f.nav[i] = *cp.nav.get(j)? as f32;
                }
            }
        }
        Some(f)
    }
}
