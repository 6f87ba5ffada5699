//! The gateway of one host of a run over several hosts: it makes the services of the other
//! hosts exist on this one, over Zenoh, so that no agent knows where the others live.
//!
//! ```text
//!  host 1 (iceoryx2 namespace iox2_<run>_.h1_)         host 0 (iox2_<run>_)
//!  tile 2_0 ──pub──▶ gateway 1 ══ Zenoh batch ══▶ gateway 0 ──proxy pub──▶ tile 1_0
//!  uav 5 ──req──▶ proxy server ═══ Request ════▶ proxy client ──req──▶ tile 1_0
//!        ◀──resp── (held request) ◀══ Response ═══ (pending)  ◀──resp──
//!  notify swarm/tile/1_0 ──▶ listener ══ Notify ══▶ notifier ──▶ tile 1_0 wakes
//! ```
//!
//! - **Exports.** For each topic whose publisher is on this host and which has subscribers on
//!   another, the gateway subscribes here and sends every sample to those hosts. Every
//!   publisher of such a topic wakes the gateway after each send (`ipc::RunBus::publisher`).
//!   For each service owned elsewhere (the orchestrator's config, the other hosts' tiles) it
//!   runs a proxy server here and forwards each request to the owner's host, holding the
//!   request until a `Response` or `Done` comes back. For each event whose listener lives on
//!   another host it listens here and forwards the wake-up.
//! - **Imports.** A forwarded sample is published by a proxy publisher (one per origin for
//!   reports, so that none carries more than one tile's backlog); a forwarded request is
//!   sent by a proxy client (one per origin client), and its response or its end goes back;
//!   a forwarded wake-up is notified here. A delivered control message wakes every agent of
//!   the host, a delivered neighbour exchange the neighbours on this host
//!   (`hosts::Plan::wake_on_delivery`): their progress copies may be stale.
//! - **Order.** Each wake-up sends one batch per peer: the samples, requests and responses it
//!   drained, then the wake-ups. Zenoh keeps one session's messages on one key in order, so
//!   a receiver sees data before the event that announces it.
//! - **Bytes.** A gateway never decodes the model: frames carry the local messages as they
//!   were sent (`postcard(version, run, body)`). It reads only `Control::Shutdown`, to end
//!   with the run, and its own hello's answer.
//! - **Faults.** A gateway that dies loses what was in flight. The orchestrator notices (its
//!   pid), starts a new one and rolls the run back once it is ready, as for a place agent.
//!   Each batch carries its sender's pid: a peer that sees a new one drops what it held for
//!   the old.
//!
//! Topology: host 0's gateway is the Zenoh router (it listens on `--router`); the others are
//! Zenoh clients of it. A batch for host h goes to key `swarm/<run>/to/h`; between two hosts
//! other than 0 it goes to `swarm/<run>/relay/h`, and host 0's gateway passes it on as it is.
//! (Zenoh 1.10 routed client-to-client puts directly, but never to a client that had
//! reconnected after a restart; host 0's own puts always arrive. One key per link keeps
//! each sender's batches in order through the relay.)

use anyhow::{anyhow, bail, Context, Result};
use msgs::hosts::{EndpointRoute, EventRoute, Plan, TopicRoute};
use msgs::ipc::{self, Bus, Client, Flow, Listener, Notifier, Publisher, Reply, Request, RunBus, Server, Subscriber, Waiter, Wake};
use msgs::service::{self, Raw};
use msgs::{Control, Frame, GatewayBatch, GatewayStats, Hello, Role, RunConfig, ToOrchestrator};
use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::{info, warn};
use zenoh::Wait;

#[derive(Debug, Clone)]
pub struct GatewayArgs {
    pub run: String,
    pub host: u16,
    /// Host 0's Zenoh endpoint (`tcp/ADDR:PORT`).
    pub router: String,
    pub connect_timeout: Duration,
}

/// The `origin` of what a gateway sends on its own behalf (its hello, its figures).
const SELF_ORIGIN: u32 = u32::MAX;

/// How long a held request stays held after its client seems to have let it go.
const LET_GO_AFTER: Duration = Duration::from_millis(500);

/// Proxy ports kept per peer and service beyond the agents that could use them; older ones
/// (of agents that were replaced) are closed, least recently used first. The config
/// service's limit counts them in (`ipc::Limits::config_clients`).
const SPARE_PROXIES: usize = ipc::PROXY_SPARE;

/// A frame as staged for sending, owning its bytes.
enum Out {
    Publish { route: TopicRoute, origin: u32, bytes: Vec<u8> },
    Request { route: EndpointRoute, origin: u32, seq: u64, bytes: Vec<u8> },
    Response { seq: u64, bytes: Vec<u8> },
    Done { seq: u64 },
    Notify(EventRoute),
}

impl Out {
    fn frame(&self) -> Frame<'_> {
        match self {
            Out::Publish { route, origin, bytes } => Frame::Publish { route: *route, origin: *origin, bytes },
            Out::Request { route, origin, seq, bytes } => Frame::Request { route: *route, origin: *origin, seq: *seq, bytes },
            Out::Response { seq, bytes } => Frame::Response { seq: *seq, bytes },
            Out::Done { seq } => Frame::Done { seq: *seq },
            Out::Notify(e) => Frame::Notify(*e),
        }
    }
}

/// What Zenoh delivered, handed from its callback thread to the gateway's loop: batches
/// for this host, and (host 0) batches to pass on to host `Some(h)`.
#[derive(Default)]
struct Inbox {
    batches: Mutex<Vec<(Option<u16>, Vec<u8>)>>,
}

/// A port kept per key, with when it was last used (for closing the oldest).
struct Kept<T> {
    port: T,
    used: u64,
}

/// Small numbers for port ids, so that frames carry a u32.
#[derive(Default)]
struct Origins {
    ids: HashMap<u128, u32>,
}

impl Origins {
    fn of(&mut self, id: u128) -> u32 {
        let n = self.ids.len() as u32;
        *self.ids.entry(id).or_insert(n)
    }
}

struct Zenoh {
    session: zenoh::Session,
    peers: BTreeMap<u16, zenoh::pubsub::Publisher<'static>>,
    _subs: Vec<zenoh::pubsub::Subscriber<()>>,
}

/// Where host `host` receives its batches.
fn key(run: &str, host: u16) -> String {
    format!("swarm/{run}/to/{host}")
}

/// Where a gateway other than host 0's sends batches for host `to` (see the module doc).
fn send_key(run: &str, from: u16, to: u16) -> String {
    if from == 0 || to == 0 {
        key(run, to)
    } else {
        format!("swarm/{run}/relay/{to}")
    }
}

fn zenoh_config(args: &GatewayArgs) -> Result<zenoh::Config> {
    let ep = &args.router;
    let json = if args.host == 0 {
        format!(
            r#"{{ mode: "router", listen: {{ endpoints: ["{ep}"], timeout_ms: 0, exit_on_failure: true }},
                scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
        )
    } else {
        let ms = args.connect_timeout.as_millis();
        format!(
            r#"{{ mode: "client", connect: {{ endpoints: ["{ep}"], timeout_ms: {ms}, exit_on_failure: true,
                  retry: {{ period_init_ms: 50, period_max_ms: 500, period_increase_factor: 2 }} }},
                scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
        )
    };
    zenoh::Config::from_json5(&json).map_err(|e| anyhow!("zenoh configuration for {ep}: {e}"))
}

fn open_zenoh(args: &GatewayArgs, inbox: &Arc<Inbox>, bell: &Arc<ipc::Doorbell>, hosts: u16) -> Result<Zenoh> {
    let session = zenoh::open(zenoh_config(args)?).wait().map_err(|e| anyhow!("zenoh session on {}: {e}", args.router))?;
    let mut keys = vec![key(&args.run, args.host)];
    if args.host == 0 {
        keys.push(format!("swarm/{}/relay/*", args.run));
    }
    let mut subs = Vec::new();
    for k in keys {
        let (inbox, bell) = (inbox.clone(), bell.clone());
        let sub = session
            .declare_subscriber(&k)
            .callback(move |sample| {
                let ke = sample.key_expr().as_str();
                let relay = if ke.contains("/relay/") { ke.rsplit('/').next().and_then(|h| h.parse::<u16>().ok()) } else { None };
                inbox.batches.lock().expect("inbox lock").push((relay, sample.payload().to_bytes().into_owned()));
                bell.ring();
            })
            .wait()
            .map_err(|e| anyhow!("zenoh subscriber {k}: {e}"))?;
        subs.push(sub);
    }
    let peers = peers_of(&session, args, hosts)?;
    Ok(Zenoh { session, peers, _subs: subs })
}

/// `CLOCK_MONOTONIC` in nanoseconds: one clock for every process of the machine.
fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec into a valid pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The gateway's ports and what it holds in flight.
struct Gateway {
    host: u16,
    run: u64,
    pid: u32,
    cfg: RunConfig,
    /// The orchestrator, looked at on every tick (a pidfd, as the agents do).
    orchestrator: ipc::ProcessWatch,
    plan: Plan,
    /// Topics published here with subscribers elsewhere, and where they go.
    exports: Vec<(TopicRoute, Subscriber<Raw>, Vec<u16>)>,
    publishers: Origins,
    /// Services owned elsewhere, served here.
    proxy_servers: Vec<(EndpointRoute, Server<Raw, Raw>)>,
    clients: Origins,
    /// Requests forwarded to their owner's host, by sequence number.
    held: HashMap<u64, (u16, Request<Raw>, Instant)>,
    next_seq: u64,
    /// Events listened to here (in the waiter's order after the gateway's own), and the
    /// hosts each is forwarded to.
    events: Vec<(EventRoute, Vec<u16>)>,
    proxy_pubs: HashMap<(TopicRoute, u16, u32), Kept<Publisher<Raw>>>,
    /// This host's control board: every control message published here is counted on it,
    /// as the orchestrator does on host 0 (`msgs::board::ControlGate`).
    control_gate: msgs::board::ControlGate,
    proxy_clients: HashMap<(EndpointRoute, u16, u32), Kept<Client<Raw, Raw>>>,
    /// Requests sent here for another host: (its host, its sequence number, the reply).
    pending: Vec<(u16, u64, Reply<Raw>)>,
    notifiers: HashMap<EventRoute, Notifier>,
    /// `Plan::wake_on_delivery` of each route delivered so far (it is asked per sample).
    wake_lists: HashMap<TopicRoute, Vec<EventRoute>>,
    /// Reports publisher for the gateway's own figures (host 0 only).
    own_reports: Option<Publisher<Raw>>,
    /// The last pid seen from each peer.
    peer_pids: HashMap<u16, u32>,
    out: BTreeMap<u16, Vec<Out>>,
    clock: u64,
    stats: GatewayStats,
    shutdown: bool,
}

pub fn run(args: GatewayArgs) -> Result<()> {
    let span = tracing::info_span!("gateway", host = args.host);
    let _g = span.enter();
    let bus = Bus::new_on(&args.run, &format!("gateway-{}", args.host), args.host)
        .with_context(|| format!("joining run {} on host {}", args.run, args.host))?;
    let inbox = Arc::new(Inbox::default());
    let bell = Arc::new(ipc::Doorbell::new()?);
    let role = Role::Gateway(args.host);
    let pid = std::process::id();
    let hello = |ready| Hello { role, pid, ready, token: ipc::run_token() };
    // Host 0 asks the orchestrator itself; the others ask through host 0's gateway, which
    // must be up for them to get anywhere.
    let (cfg, zenoh, config_client) = if args.host == 0 {
        let (cfg, client) = ipc::fetch_config(&bus, role, args.connect_timeout).context("asking the orchestrator")?;
        let z = open_zenoh(&args, &inbox, &bell, cfg.hosts)?;
        (cfg, z, Some(client))
    } else {
        // the hosts' count comes with the configuration: open a publisher to host 0 first
        let z = open_zenoh(&args, &inbox, &bell, 1)?;
        let cfg = remote_hello(&args, &bus, &z, &inbox, &msgs::encode(bus.run, &hello(false)))?;
        let z = Zenoh { peers: peers_of(&z.session, &args, cfg.hosts)?, ..z };
        (cfg, z, None)
    };
    if cfg.hosts <= args.host {
        bail!("host {} does not exist: the run has {} hosts", args.host, cfg.hosts);
    }
    let bus = bus.for_run(&cfg);
    let sched = cfg.sched;
    let (mut gw, listeners) = Gateway::open(&bus, cfg, pid)?;
    let mut waiter = Waiter::new(listeners, ipc::AGENT_TICK)?.with_doorbell(bell);
    match &config_client {
        Some(c) => ipc::announce_ready(c, &bus, role).context("announcing readiness")?,
        None => {
            let bytes = msgs::encode(bus.run, &hello(true));
            let seq = gw.seq();
            gw.stage(0, Out::Request { route: EndpointRoute::Config, origin: SELF_ORIGIN, seq, bytes });
        }
    }
    // the run's policy once started up (see `ipc::set_sched`; the Zenoh threads keep theirs)
    ipc::set_sched(sched).context("the run's scheduling policy")?;
    info!(exports = gw.exports.len(), proxy_servers = gw.proxy_servers.len(), events = gw.events.len(), "ready");
    let end = waiter.run_fired(|wake, _stats, fired| gw.on_wake(&bus, &zenoh, &inbox, wake, fired))?;
    if end == Wake::Terminate {
        info!("termination requested");
    }
    gw.flush(&zenoh)?;
    Ok(())
}

fn peers_of(session: &zenoh::Session, args: &GatewayArgs, hosts: u16) -> Result<BTreeMap<u16, zenoh::pubsub::Publisher<'static>>> {
    let mut peers = BTreeMap::new();
    for h in (0..hosts).filter(|&h| h != args.host) {
        let k = send_key(&args.run, args.host, h);
        let p = session
            .declare_publisher(k.clone())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| anyhow!("zenoh publisher {k}: {e}"))?;
        peers.insert(h, p);
    }
    Ok(peers)
}

/// A gateway of host > 0 says hello through host 0's gateway (again every half second:
/// host 0's subscriber may not exist yet) and returns the run's configuration.
fn remote_hello(args: &GatewayArgs, bus: &Bus, z: &Zenoh, inbox: &Inbox, hello: &[u8]) -> Result<RunConfig> {
    let start = Instant::now();
    let seq = (std::process::id() as u64) << 32;
    let mut sent: Option<Instant> = None;
    loop {
        if sent.is_none_or(|t| t.elapsed() > Duration::from_millis(500)) {
            let frames = vec![Frame::Request { route: EndpointRoute::Config, origin: SELF_ORIGIN, seq, bytes: hello }];
            let batch = GatewayBatch { from: args.host, pid: std::process::id(), sent_ns: monotonic_ns(), frames };
            z.peers[&0].put(msgs::encode(bus.run, &batch)).wait().map_err(|e| anyhow!("zenoh put to host 0: {e}"))?;
            sent = Some(Instant::now());
        }
        for (_, b) in std::mem::take(&mut *inbox.batches.lock().expect("inbox lock")) {
            let Ok(batch) = msgs::decode::<GatewayBatch>(bus.run, &b) else { continue };
            for f in batch.frames {
                if let Frame::Response { seq: s, bytes } = f {
                    if s == seq {
                        return msgs::decode::<RunConfig>(bus.run, bytes).context("the run configuration from host 0");
                    }
                }
            }
        }
        if start.elapsed() > args.connect_timeout {
            bail!("no answer from host 0's gateway ({}) within {:?}", args.router, args.connect_timeout);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

impl Gateway {
    /// Open every port of the gateway; returns it and its listeners (the gateway's own
    /// event first, then one per forwarded event, in `events` order).
    fn open(bus: &RunBus, cfg: RunConfig, pid: u32) -> Result<(Gateway, Vec<Listener>)> {
        let plan = cfg.plan();
        let h = bus.host;
        let (s, tiling) = (&cfg.scenario, &cfg.tiling);
        let mut routes = vec![TopicRoute::Control, TopicRoute::Reports, TopicRoute::Beacon];
        for &t in plan.tiles() {
            routes.push(TopicRoute::Neighbours(t));
            routes.push(TopicRoute::Progress(t));
        }
        let mut exports = Vec::new();
        for r in routes {
            if plan.crosses(r, h) {
                let to = if r == TopicRoute::Reports { vec![0] } else { plan.topic_hosts(r).1 };
                let sub = bus.subscriber(&service::topic_for(r, s, tiling)).with_context(|| format!("subscribing {r:?}"))?;
                exports.push((r, sub, to));
            }
        }
        let mut proxy_servers = Vec::new();
        if h != 0 {
            proxy_servers.push((EndpointRoute::Config, bus.server(&service::endpoint_for(EndpointRoute::Config, &cfg))?));
        }
        if plan.uavs_of(h).next().is_some() {
            for &t in plan.tiles().iter().filter(|&&t| plan.tile_host(t) != h) {
                let r = EndpointRoute::Tile(t);
                proxy_servers.push((r, bus.server(&service::endpoint_for(r, &cfg)).with_context(|| format!("proxy server of tile {t}"))?));
            }
        }
        let mut events: Vec<(EventRoute, Vec<u16>)> = Vec::new();
        for &t in plan.tiles() {
            if plan.tile_host(t) != h {
                events.push((EventRoute::Tile(t), vec![plan.tile_host(t)]));
            }
        }
        for k in 0..plan.uavs() as u16 {
            if plan.uav_host(k) != h {
                events.push((EventRoute::Uav(k), vec![plan.uav_host(k)]));
            }
        }
        if h != 0 {
            events.push((EventRoute::Orchestrator, vec![0]));
        }
        if plan.uavs() > 0 && plan.uav_host(0) == h && plan.leader_crosses() {
            events.push((EventRoute::Leader, plan.topic_hosts(TopicRoute::Beacon).1));
        }
        let mut listeners = vec![bus.listener(&service::gateway_event()).context("gateway listener")?];
        for (e, _) in &events {
            listeners.push(bus.listener(&service::event_for(*e)).with_context(|| format!("listener of {e:?}"))?);
        }
        let own_reports = if h == 0 { Some(bus.publisher(&service::topic_for(TopicRoute::Reports, s, tiling))?) } else { None };
        let gw = Gateway {
            host: h,
            run: bus.run,
            pid,
            plan,
            exports,
            publishers: Origins::default(),
            proxy_servers,
            clients: Origins::default(),
            held: HashMap::new(),
            next_seq: 1,
            events,
            proxy_pubs: HashMap::new(),
            control_gate: msgs::board::ControlGate::open(&bus.cfg.global.prefix.to_string())?,
            proxy_clients: HashMap::new(),
            pending: Vec::new(),
            notifiers: HashMap::new(),
            wake_lists: HashMap::new(),
            own_reports,
            peer_pids: HashMap::new(),
            out: BTreeMap::new(),
            clock: 0,
            stats: GatewayStats { host: h, ..GatewayStats::default() },
            shutdown: false,
            orchestrator: ipc::ProcessWatch::new(cfg.orchestrator_pid),
            cfg,
        };
        Ok((gw, listeners))
    }

    /// A sequence number no other incarnation of this gateway uses.
    fn seq(&mut self) -> u64 {
        self.next_seq += 1;
        ((self.pid as u64) << 32) | (self.next_seq & 0xffff_ffff)
    }

    fn stage(&mut self, to: u16, f: Out) {
        self.out.entry(to).or_default().push(f);
    }

    fn on_wake(&mut self, bus: &RunBus, z: &Zenoh, inbox: &Inbox, wake: Wake, fired: &[bool]) -> Result<Flow> {
        self.clock += 1;
        let batches = std::mem::take(&mut *inbox.batches.lock().expect("inbox lock"));
        for (relay, b) in &batches {
            match relay {
                // host 0 passes a batch between two other hosts on as it is
                Some(to) => match z.peers.get(to) {
                    Some(p) => p.put(b.clone()).wait().map_err(|e| anyhow!("zenoh put to host {to}: {e}"))?,
                    None => self.stats.dropped += 1,
                },
                None => self.deliver(bus, b)?,
            }
        }
        self.export()?;
        // the wake-ups go after the data they announce
        for (i, (e, to)) in self.events.iter().enumerate() {
            if fired.get(i + 1).copied().unwrap_or(false) {
                for &h in to {
                    self.out.entry(h).or_default().push(Out::Notify(*e));
                }
            }
        }
        if wake == Wake::Tick {
            if !self.orchestrator.alive() {
                bail!("host {}: the orchestrator (pid {}) is gone; exiting", self.host, self.cfg.orchestrator_pid);
            }
            self.publish_stats()?;
            for k in self.proxy_pubs.values() {
                k.port.update_connections();
            }
        }
        self.flush(z)?;
        Ok(if self.shutdown { Flow::Stop } else { Flow::Continue })
    }

    /// Apply one batch from a peer.
    fn deliver(&mut self, bus: &RunBus, bytes: &[u8]) -> Result<()> {
        let batch = match msgs::decode::<GatewayBatch>(self.run, bytes) {
            Ok(b) => b,
            Err(e) => {
                self.stats.dropped += 1;
                warn!(%e, "dropped a batch");
                return Ok(());
            }
        };
        let from = batch.from;
        let before = self.peer_pids.insert(from, batch.pid);
        if before.is_none() {
            info!(peer = from, pid = batch.pid, "first batch from a peer");
        }
        if before.is_some_and(|p| p != batch.pid) {
            // a new incarnation: what was in flight with the old one is lost (the run rolls
            // back); let its requests go
            info!(peer = from, pid = batch.pid, "peer gateway restarted");
            // Its requests still pending here can never be answered (they all came before this
            // batch). Requests held here for it are not dropped: some went to the new
            // incarnation already; those that were lost are let go by their clients at the
            // roll-back (see `export`).
            self.pending.retain(|(h, _, _)| *h != from);
        }
        for f in batch.frames {
            match f {
                Frame::Publish { route, origin, bytes } => self.publish(bus, route, from, origin, bytes)?,
                Frame::Request { route, origin, seq, bytes } => self.request(bus, route, from, origin, seq, bytes)?,
                Frame::Response { seq, bytes } => match self.held.remove(&seq) {
                    Some((_, req, _)) => {
                        if let Err(e) = req.respond_bytes(bytes) {
                            warn!(%e, "a response could not be passed on");
                        }
                        tracing::debug!(seq, connected = req.is_connected(), "response passed on");
                    }
                    None => tracing::debug!(seq, "a response for no held request"),
                },
                Frame::Done { seq } => drop(self.held.remove(&seq)),
                Frame::Notify(e) => self.notify(bus, e)?,
            }
        }
        let now = monotonic_ns();
        self.stats.batches_in += 1;
        self.stats.hop_us_sum += now.saturating_sub(batch.sent_ns) / 1_000;
        Ok(())
    }

    fn notify(&mut self, bus: &RunBus, e: EventRoute) -> Result<()> {
        if let std::collections::hash_map::Entry::Vacant(v) = self.notifiers.entry(e) {
            v.insert(bus.notifier(&service::event_for(e)).with_context(|| format!("notifier of {e:?}"))?);
        }
        ipc::notify(&self.notifiers[&e]);
        Ok(())
    }

    fn publish(&mut self, bus: &RunBus, route: TopicRoute, from: u16, origin: u32, bytes: &[u8]) -> Result<()> {
        // one proxy per origin for reports (each tile's backlog in its own buffer), one per
        // route otherwise (a topic has one live publisher)
        let origin = if route == TopicRoute::Reports { origin } else { 0 };
        let k = (route, from, origin);
        if !self.proxy_pubs.contains_key(&k) {
            let cap = match route {
                TopicRoute::Reports => self.plan.tiles_of(from).count() + 1 + SPARE_PROXIES,
                _ => usize::MAX,
            };
            evict(&mut self.proxy_pubs, |key| key.0 == route && key.1 == from, cap.saturating_sub(1));
            match bus.publisher(&service::topic_for(route, &self.cfg.scenario, &self.cfg.tiling)) {
                Ok(p) => {
                    self.proxy_pubs.insert(k, Kept { port: p, used: self.clock });
                }
                Err(e) => {
                    self.stats.dropped += 1;
                    warn!(%e, ?route, "no proxy publisher; a sample is lost");
                    return Ok(());
                }
            }
        }
        let p = self.proxy_pubs.get_mut(&k).expect("inserted");
        p.used = self.clock;
        p.port.send_bytes(bytes)?;
        if route == TopicRoute::Control {
            // counted after it is sent and before its audience is woken (below)
            self.control_gate.sent();
            if msgs::decode::<Control>(self.run, bytes) == Ok(Control::Shutdown) {
                self.shutdown = true;
            }
        }
        let (plan, host) = (&self.plan, self.host);
        let n = self.wake_lists.entry(route).or_insert_with(|| plan.wake_on_delivery(route, host)).len();
        for i in 0..n {
            let e = self.wake_lists[&route][i];
            self.notify(bus, e)?;
        }
        Ok(())
    }

    fn request(&mut self, bus: &RunBus, route: EndpointRoute, from: u16, origin: u32, seq: u64, bytes: &[u8]) -> Result<()> {
        let k = (route, from, origin);
        if !self.proxy_clients.contains_key(&k) {
            // room first: the agents of `from` that may ask (replaced ones leave proxies)
            // (config: per peer, its agents and gateway; a tile: every UAV)
            let per_peer = route == EndpointRoute::Config;
            let cap = proxy_client_cap(&self.plan, self.host, route, from);
            evict(&mut self.proxy_clients, |key| key.0 == route && (!per_peer || key.1 == from), cap.saturating_sub(1));
            match bus.client(&service::endpoint_for(route, &self.cfg)) {
                Ok(c) => {
                    self.proxy_clients.insert(k, Kept { port: c, used: self.clock });
                }
                Err(e) => {
                    self.stats.dropped += 1;
                    warn!(%e, ?route, "no proxy client; the request is let go");
                    self.stage(from, Out::Done { seq });
                    return Ok(());
                }
            }
        }
        let c = self.proxy_clients.get_mut(&k).expect("inserted");
        c.used = self.clock;
        tracing::debug!(seq, ?route, from, origin, "request sent here");
        match c.port.request_bytes(bytes) {
            Ok(reply) => self.pending.push((from, seq, reply)),
            Err(e) => {
                // a full client (a UAV's request not let go yet): the UAV's timeout or the
                // next roll-back covers it
                self.stats.dropped += 1;
                warn!(%e, ?route, "a forwarded request could not be sent");
                self.stage(from, Out::Done { seq });
            }
        }
        Ok(())
    }

    /// Drain what this host's agents sent to other hosts.
    fn export(&mut self) -> Result<()> {
        let mut staged: Vec<(u16, Out)> = Vec::new();
        let run = self.run;
        for (route, sub, to) in &self.exports {
            let (publishers, shutdown) = (&mut self.publishers, &mut self.shutdown);
            sub.for_each_sample_from(|origin, bytes| {
                let origin = if *route == TopicRoute::Reports { publishers.of(origin.value()) } else { 0 };
                *shutdown |= *route == TopicRoute::Control && msgs::decode::<Control>(run, bytes) == Ok(Control::Shutdown);
                for &h in to {
                    staged.push((h, Out::Publish { route: *route, origin, bytes: bytes.to_vec() }));
                }
            })?;
        }
        for i in 0..self.proxy_servers.len() {
            let route = self.proxy_servers[i].0;
            loop {
                let req = match self.proxy_servers[i].1.receive_raw() {
                    Ok(Some(r)) => r,
                    Ok(None) => break,
                    // every client's requests are held here until their answers come back
                    // (a peer that died): the rest waits for the next wake-up
                    Err(e) => {
                        warn!(%e, ?route, "a request waits");
                        break;
                    }
                };
                let seq = self.seq();
                tracing::debug!(seq, ?route, "request forwarded");
                let origin = self.clients.of(req.origin().value());
                let owner = self.plan.endpoint_owner(route);
                staged.push((owner, Out::Request { route, origin, seq, bytes: req.payload().to_vec() }));
                // held until the owner's `Response` or `Done`
                self.held.insert(seq, (owner, req, Instant::now()));
            }
        }
        // A client that gave up waiting (a roll-back, a timeout, a request lost with a
        // gateway that died) gets its slot on the server back. Not at once: a request of a
        // client the server has just met reads as let go for a moment.
        self.held.retain(|_, (_, r, since)| since.elapsed() < LET_GO_AFTER || r.is_connected());
        // responses of this host's servers to requests of other hosts
        let mut keep = Vec::with_capacity(self.pending.len());
        for (from, seq, reply) in std::mem::take(&mut self.pending) {
            let mut got = Vec::new();
            reply.receive_bytes(|b| got.push(b.to_vec()))?;
            if got.is_empty() && reply.is_connected() {
                keep.push((from, seq, reply));
                continue;
            }
            if got.is_empty() {
                reply.receive_bytes(|b| got.push(b.to_vec()))?;
            }
            match got.pop() {
                Some(bytes) => staged.push((from, Out::Response { seq, bytes })),
                None => staged.push((from, Out::Done { seq })),
            }
        }
        self.pending = keep;
        for (h, f) in staged {
            self.stage(h, f);
        }
        Ok(())
    }

    fn publish_stats(&mut self) -> Result<()> {
        let bytes = msgs::encode(self.run, &ToOrchestrator::Gateway(self.stats));
        match &self.own_reports {
            Some(p) => {
                p.send_bytes(&bytes)?;
            }
            None => self.stage(0, Out::Publish { route: TopicRoute::Reports, origin: SELF_ORIGIN, bytes }),
        }
        Ok(())
    }

    /// Send one batch to every peer something is staged for.
    fn flush(&mut self, z: &Zenoh) -> Result<()> {
        for (h, frames) in std::mem::take(&mut self.out) {
            if frames.is_empty() {
                continue;
            }
            let Some(p) = z.peers.get(&h) else { continue };
            let batch =
                GatewayBatch { from: self.host, pid: self.pid, sent_ns: monotonic_ns(), frames: frames.iter().map(Out::frame).collect() };
            let bytes = msgs::encode(self.run, &batch);
            self.stats.batches_out += 1;
            self.stats.frames_out += frames.len() as u64;
            self.stats.bytes_out += bytes.len() as u64;
            p.put(bytes).wait().map_err(|e| anyhow!("zenoh put to host {h}: {e}"))?;
        }
        Ok(())
    }
}

/// Close the least recently used ports among those `matching` until at most `cap` remain.
/// How many proxy clients of `route` this gateway (of `host`) keeps for peer `from` (config)
/// or for all peers together (a tile), least recently used ones closed first: room for the
/// agents that may ask, plus [`SPARE_PROXIES`] of replaced ones.
///
/// A tile's service allows `uavs + ipc::SPARE` clients in all, and this host's own UAVs hold
/// one each: proxies are for the other hosts' UAVs only, so that the two together never
/// outgrow the service however long the run (a UAV that reopens its link to a tile comes
/// back as a new origin, and the proxy of its old one is the least recently used).
fn proxy_client_cap(plan: &msgs::hosts::Plan, host: u16, route: EndpointRoute, from: u16) -> usize {
    match route {
        EndpointRoute::Config => plan.tiles_of(from).count() + plan.uavs_of(from).count() + 1 + SPARE_PROXIES,
        EndpointRoute::Tile(_) => plan.uavs() - plan.uavs_of(host).count() + SPARE_PROXIES,
    }
}

fn evict<K: Copy + Eq + std::hash::Hash, T>(ports: &mut HashMap<K, Kept<T>>, matching: impl Fn(&K) -> bool, cap: usize) {
    loop {
        let mine: Vec<(K, u64)> = ports.iter().filter(|(k, _)| matching(k)).map(|(k, v)| (*k, v.used)).collect();
        if mine.len() <= cap {
            return;
        }
        let oldest = mine.iter().min_by_key(|(_, u)| *u).map(|(k, _)| *k).expect("non-empty");
        ports.remove(&oldest);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_between_two_hosts_other_than_0_go_through_the_relay() {
        assert_eq!(send_key("r", 0, 2), "swarm/r/to/2");
        assert_eq!(send_key("r", 2, 0), "swarm/r/to/0");
        assert_eq!(send_key("r", 1, 3), "swarm/r/relay/3");
        assert_eq!(key("r", 3), "swarm/r/to/3");
    }

    #[test]
    fn eviction_closes_the_least_recently_used_of_a_kind() {
        let mut m: HashMap<(u8, u8), Kept<()>> = HashMap::new();
        for (k, used) in [((0, 1), 5), ((0, 2), 1), ((0, 3), 9), ((1, 1), 0)] {
            m.insert(k, Kept { port: (), used });
        }
        evict(&mut m, |k| k.0 == 0, 2);
        let mut left: Vec<_> = m.keys().copied().collect();
        left.sort();
        // (0, 2) was the oldest of kind 0; kind 1 is not touched however old
        assert_eq!(left, vec![(0, 1), (0, 3), (1, 1)]);
        evict(&mut m, |k| k.0 == 0, 5);
        assert_eq!(m.len(), 3);
    }

    #[test]
    fn a_tiles_proxies_and_its_hosts_own_uavs_fit_its_service() {
        let sc = msgs::Scenario::preset("paper-100").unwrap();
        for (hosts, tiles) in [(2u16, (4, 4)), (4, (4, 4)), (16, (16, 1))] {
            let tiling = msgs::grid::Tiling::even(sc.width, sc.height, tiles.0, tiles.1, 4).unwrap();
            let plan = msgs::hosts::Plan::new(hosts, &sc, &tiling);
            for h in 0..hosts {
                let t = plan.tiles_of(h).next().unwrap();
                let proxies = proxy_client_cap(&plan, h, EndpointRoute::Tile(t), (h + 1) % hosts);
                let local = plan.uavs_of(h).count();
                // the tile's service: uavs + SPARE clients (msgs::ipc Limits)
                assert!(proxies + local <= plan.uavs() + ipc::SPARE, "{hosts} hosts, host {h}: {proxies} proxies + {local} UAVs");
                assert!(proxies >= plan.uavs() - local, "{hosts} hosts, host {h}: no room for every remote UAV");
            }
        }
    }

    #[test]
    fn origins_are_small_and_stable() {
        let mut o = Origins::default();
        assert_eq!((o.of(77), o.of(5), o.of(77), o.of(9)), (0, 1, 0, 2));
    }

    #[test]
    fn staged_frames_borrow_their_bytes() {
        let o = Out::Response { seq: 4, bytes: vec![1, 2, 3] };
        assert_eq!(o.frame(), Frame::Response { seq: 4, bytes: &[1, 2, 3] });
    }
}
