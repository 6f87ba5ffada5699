//! The iceoryx2 adapter every process uses: one per-run configuration (prefix and limits),
//! one place where every service is opened with its limits, and typed send/receive helpers
//! over postcard bytes. Enabled with the `ipc` feature.
//!
//! Limits are derived from the run's size ([`Limits::for_run`]), which every agent knows from
//! the [`crate::RunConfig`] before it opens any service but `config`; so every process asks
//! for the same limits and no opener is refused.

use crate::hosts::Plan;
use crate::service::{Endpoint, Raw, Topic};
use crate::{decode, service, WireError};
use iceoryx2::prelude::*;
use serde::{de::DeserializeOwned, Serialize};
use std::marker::PhantomData;
use std::path::Path;
use std::time::{Duration, Instant};

pub use iceoryx2;

pub type Svc = ipc::Service;
type RawPub = iceoryx2::port::publisher::Publisher<Svc, [u8], ()>;
type RawSub = iceoryx2::port::subscriber::Subscriber<Svc, [u8], ()>;
type RawClient = iceoryx2::port::client::Client<Svc, [u8], (), [u8], ()>;
type RawServer = iceoryx2::port::server::Server<Svc, [u8], (), [u8], ()>;
type RawPending = iceoryx2::pending_response::PendingResponse<Svc, [u8], (), [u8], ()>;
type RawActive = iceoryx2::active_request::ActiveRequest<Svc, [u8], (), [u8], ()>;
pub type Notifier = iceoryx2::port::notifier::Notifier<Svc>;
/// Which publisher sent a sample (a gateway keeps one proxy per origin).
pub type PublisherId = iceoryx2::identifiers::UniquePublisherId;
/// Which client sent a request.
pub type ClientId = iceoryx2::identifiers::UniqueClientId;
pub type Listener = iceoryx2::port::listener::Listener<Svc>;
type ReqResFactory = iceoryx2::service::port_factory::request_response::PortFactory<Svc, [u8], (), [u8], ()>;
type PubSubFactory = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, [u8], ()>;
type EventFactory = iceoryx2::service::port_factory::event::PortFactory<Svc>;

pub use crate::service::Kind;

/// An iceoryx2 failure, naming the service or resource.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("iceoryx2 {what} `{name}`: {detail}")]
    Port { what: &'static str, name: String, detail: String },
    #[error("no orchestrator serves run `{run}` (service `{name}` not found after {waited:?})")]
    NoOrchestrator { run: String, name: String, waited: Duration },
    #[error("run name `{run}` is in use by a live run; choose another --run-name (nothing was touched)")]
    RunInUse { run: String },
    #[error("request on `{name}` timed out after {waited:?}")]
    Timeout { name: String, waited: Duration },
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error("scheduling policy `{policy}` refused: {why}{hint}")]
    Sched { policy: &'static str, why: String, hint: &'static str },
}

fn port_err(what: &'static str, name: &str, e: impl std::fmt::Debug) -> IpcError {
    IpcError::Port { what, name: name.to_string(), detail: format!("{e:?}") }
}

/// Port limits of a run; every process computes the same from the run's size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    pub tiles: usize,
    pub uavs: usize,
    pub lookahead: usize,
}

impl Limits {
    pub fn for_run(tiles: usize, uavs: usize, lookahead: u32) -> Limits {
        Limits { tiles, uavs, lookahead: lookahead as usize }
    }
    /// Every process of the run, and room for a few replacements that open their ports
    /// while a dead process's are not yet removed (the orchestrator removes them before it
    /// starts a replacement, [`Bus::cleanup_dead`]). Shared memory grows with these limits
    /// (a sender's segment is sized for every receiver it could have), so they are tight.
    fn agents(&self) -> usize {
        self.tiles + self.uavs + SPARE
    }
}

/// Connections of departed senders a receiving port keeps (see [`run_config`]).
const EXPIRED_CONNECTIONS: usize = 8;

/// Connections of departed clients a server keeps, each possibly with a request the server
/// still holds (see [`run_config`]): as many UAVs as may leave one tile at once.
const SERVER_EXPIRED_CONNECTIONS: usize = 128;

/// Ports beyond one per process that a service allows (see `Limits::agents`).
const SPARE: usize = 8;

/// One process's membership of a run: its iceoryx2 node under the run's prefix. Before the
/// process knows the run's size it can only ask for the configuration and watch the view
/// ([`Bus::config_client`], [`Bus::view_subscriber`]); [`Bus::with_limits`] then gives the
/// [`RunBus`] that opens the run's services.
pub struct Bus {
    pub run_name: String,
    pub run: u64,
    /// The host whose namespace this bus is in (0 on a run of one host).
    pub host: u16,
    pub cfg: Config,
    pub node: Node<Svc>,
}

/// A [`Bus`] that knows the run's size: every service it opens asks for the same limits
/// ([`Limits::for_run`]), so no opener is refused.
pub struct RunBus {
    bus: Bus,
    limits: Limits,
    /// Where the run's agents live, when it spans several hosts: publishers of topics that
    /// cross to another host wake this host's gateway after each send.
    plan: Option<Plan>,
}

impl std::ops::Deref for RunBus {
    type Target = Bus;
    fn deref(&self) -> &Bus {
        &self.bus
    }
}

/// Where iceoryx2 keeps its node, service and port-tag files: on tmpfs beside the shared
/// memory, not under `/tmp` (a disk here), because creating a port writes and fsyncs tag
/// files, and UAVs and tiles open ports as the UAVs roam: on disk that cost was a visible
/// part of every step. `iox2` (the CLI) finds it through a `config/iceoryx2.toml` with
/// `root-path-unix` set to this.
pub const ROOT_PATH: &str = "/dev/shm/swarm-iceoryx2/";

/// The iceoryx2 configuration of run `run_name`: its own prefix, the tmpfs root path, no
/// console logging.
pub fn run_config(run_name: &str) -> Result<Config, IpcError> {
    run_config_on(run_name, 0)
}

/// The environment variable that tells an agent which host of its run it is on (absent: 0).
pub const HOST_VAR: &str = "SWARM_HOST";

/// This process's host: `SWARM_HOST`, or 0.
pub fn host_from_env() -> Result<u16, IpcError> {
    match std::env::var(HOST_VAR) {
        Err(_) => Ok(0),
        Ok(v) => v.trim().parse::<u16>().ok().filter(|&h| h < crate::hosts::MAX_HOSTS).ok_or_else(|| IpcError::Port {
            what: "host",
            name: format!("{HOST_VAR}={v}"),
            detail: format!("a host is a number from 0 to {}", crate::hosts::MAX_HOSTS - 1),
        }),
    }
}

/// The iceoryx2 namespace of host `host` of run `run_name`: host 0 has the run's own prefix
/// (`iox2_<run>_`) and [`ROOT_PATH`]; host `h > 0` has `iox2_<run>_.h<h>_` (no run name
/// holds a '.', so no run's prefix is another host's) and `ROOT_PATH/h<h>/`. Processes of
/// two hosts never open one file.
pub fn namespace(run_name: &str, host: u16) -> (String, String) {
    let base = service::iox_prefix(run_name);
    match host {
        0 => (base, ROOT_PATH.to_string()),
        h => (format!("{base}.h{h}_"), format!("{ROOT_PATH}h{h}/")),
    }
}

/// [`run_config`] for host `host` of the run ([`namespace`]).
pub fn run_config_on(run_name: &str, host: u16) -> Result<Config, IpcError> {
    let mut cfg = Config::default();
    let (prefix, root_path) = namespace(run_name, host);
    cfg.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| port_err("prefix", &prefix, e))?;
    let root = iceoryx2::prelude::Path::new(root_path.as_bytes()).map_err(|e| port_err("root path", &root_path, e))?;
    cfg.global.set_root_path(&root);
    // No scan for dead nodes when a node is created or dropped or a service is opened: each
    // scan reads the details file of every node of the service (or of the run), so with 165
    // processes start-up went quadratic and a UAV entering a tile for the first time spent
    // milliseconds opening its ports. The orchestrator removes what a dead agent left
    // ([`Bus::cleanup_dead`]) before it starts the replacement, and the run's files after it.
    cfg.global.node.cleanup_dead_nodes_on_creation = false;
    cfg.global.node.cleanup_dead_nodes_on_destruction = false;
    cfg.global.service.cleanup_dead_nodes_on_open = false;
    // A receiving port keeps the connections of senders that left until it has read what they
    // sent, in a table of this many slots (128 by default, allocated up front: 464 KiB per
    // subscriber or client, 16 MiB of a place agent's 27). Senders leave only when an agent
    // dies or a UAV closes the ports of a tile it left, a few at a time; what an expired
    // connection still holds is of an old epoch or already answered.
    // A server is the exception: a place agent holds the queries of its UAVs until its halo is
    // complete, and iceoryx2 panics (receiver.rs, "Expired connection buffer exceeded") when
    // more clients leave with a request still held than the table has slots. With 8, killing
    // a dozen UAVs of one tile at once took the tile down with them (swarm-200 on 2x2
    // tiles, 25 UAVs a tile). There is one server a process, so it keeps iceoryx2's 128.
    cfg.defaults.publish_subscribe.subscriber_expired_connection_buffer = EXPIRED_CONNECTIONS;
    cfg.defaults.request_response.client_expired_connection_buffer = EXPIRED_CONNECTIONS;
    cfg.defaults.request_response.server_expired_connection_buffer = SERVER_EXPIRED_CONNECTIONS;
    Ok(cfg)
}

impl Bus {
    /// Create this process's node in run `run_name`, on the host `SWARM_HOST` names.
    pub fn new(run_name: &str, node_name: &str) -> Result<Bus, IpcError> {
        Bus::new_on(run_name, node_name, host_from_env()?)
    }

    /// Create this process's node in run `run_name` on host `host`.
    pub fn new_on(run_name: &str, node_name: &str, host: u16) -> Result<Bus, IpcError> {
        let cfg = run_config_on(run_name, host)?;
        let node = NodeBuilder::new()
            .name(&NodeName::new(node_name).map_err(|e| port_err("node name", node_name, e))?)
            .config(&cfg)
            .create::<Svc>()
            .map_err(|e| port_err("node", node_name, e))?;
        Ok(Bus { run_name: run_name.to_string(), run: crate::run_id(run_name), host, cfg, node })
    }

    /// This bus for a run of `limits`' size on one host.
    pub fn with_limits(self, limits: Limits) -> RunBus {
        RunBus { bus: self, limits, plan: None }
    }

    /// This bus for the run `cfg` describes: its size, and where its agents live.
    pub fn for_run(self, cfg: &crate::RunConfig) -> RunBus {
        let limits = Limits::for_run(cfg.tiling.nx() * cfg.tiling.ny(), cfg.scenario.n_uavs(), cfg.lookahead);
        let plan = cfg.plan();
        RunBus { bus: self, limits, plan: plan.is_multi_host().then_some(plan) }
    }

    fn name(name: &str) -> Result<ServiceName, IpcError> {
        ServiceName::new(name).map_err(|e| port_err("service name", name, e))
    }

    /// A client of the orchestrator's config service, which must exist: retried until
    /// `wait` has passed, then [`IpcError::NoOrchestrator`]. An opener that sets no limits
    /// takes the creator's, so this needs none.
    pub fn config_client(&self, wait: Duration) -> Result<Client<crate::Hello, crate::RunConfig>, IpcError> {
        let ep = service::config();
        let start = Instant::now();
        let sname = Self::name(ep.name())?;
        loop {
            match self.node.service_builder(&sname).request_response::<[u8], [u8]>().open() {
                Ok(f) => {
                    let port = f
                        .client_builder()
                        .initial_max_slice_len(ep.request_len())
                        .allocation_strategy(AllocationStrategy::Static)
                        .create()
                        .map_err(|e| port_err("client", ep.name(), e))?;
                    return Ok(Client { port, name: ep.name().into(), _t: PhantomData });
                }
                Err(_) if start.elapsed() < wait => std::thread::sleep(Duration::from_millis(50)),
                Err(_) => {
                    return Err(IpcError::NoOrchestrator {
                        run: self.run_name.clone(),
                        name: ep.name().to_string(),
                        waited: start.elapsed(),
                    })
                }
            }
        }
    }

    /// Remove what dead processes of this run left behind (cheap when there are none).
    pub fn cleanup_dead(&self) -> usize {
        cleanup_dead_in(&self.cfg)
    }
}

/// Remove what dead processes left in the namespace of `cfg` (another host's, say).
pub fn cleanup_dead_in(cfg: &Config) -> usize {
    {
        let mut removed = 0;
        let _ = Node::<Svc>::list(cfg, |state| {
            if let NodeState::Dead(view) = state {
                if view.try_remove_stale_resources().is_ok() {
                    removed += 1;
                }
            }
            CallbackProgression::Continue
        });
        removed
    }
}

impl RunBus {
    fn pubsub(&self, name: &str, kind: Kind) -> Result<PubSubFactory, IpcError> {
        let l = self.limits;
        let (pubs, subs, buffer, history) = match kind {
            Kind::Control => (2, l.agents(), 16, 1),
            Kind::Reports => (2 * l.tiles + 2, 2, l.lookahead + 4, 0),
            Kind::Neighbours => (2, 18, 4, 0),
            Kind::Beacon => (2, 2 * l.uavs + 2, l.lookahead + 8, l.lookahead + 8),
            // at most the 16 tiles two away (24 within two), and a few replacements
            Kind::Progress => (2, 24 + SPARE, 2, 1),
            Kind::View => return self.bus.view_pubsub(name),
        };
        let sname = Bus::name(name)?;
        retry(|| {
            self.node
                .service_builder(&sname)
                .publish_subscribe::<[u8]>()
                .max_publishers(pubs)
                .max_subscribers(subs)
                .max_nodes(l.agents() + 2)
                .subscriber_max_buffer_size(buffer)
                .subscriber_max_borrowed_samples(1)
                .history_size(history)
                .enable_safe_overflow(matches!(kind, Kind::Beacon | Kind::Progress))
                .open_or_create()
        })
        .map_err(|e| port_err("publish-subscribe service", name, e))
    }

    /// A publisher of `topic`, its samples sized by the topic's bound.
    pub fn publisher<T>(&self, topic: &Topic<T>) -> Result<Publisher<T>, IpcError> {
        let name = topic.name();
        // Nobody may block on a process that stopped reading: a dead one whose ports were not
        // cleaned up yet (a zombie nobody reaped keeps its node alive to iceoryx2), or a
        // stopped one. A full buffer drops the sample for that receiver only. For control,
        // beacons and progress that is by design; neighbour exchanges are bounded by the
        // protocol (a live neighbour is at most one exchange ahead, far below the buffer), so
        // only a dead receiver ever loses one. Reports go to the one orchestrator, which the
        // clock keeps within the buffer: lossless.
        let backpressure =
            if topic.kind() != Kind::Reports { BackpressureStrategy::DiscardData } else { BackpressureStrategy::RetryUntilDelivered };
        let port = self
            .pubsub(name, topic.kind())?
            .publisher_builder()
            .backpressure_strategy(backpressure)
            .initial_max_slice_len(topic.max_len())
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| port_err("publisher", name, e))?;
        let here = self.bus.host;
        let crosses = topic.route().is_some_and(|r| self.plan.as_ref().is_some_and(|p| p.crosses(r, here)));
        let wake = if crosses { Some(self.notifier(&service::gateway_event())?) } else { None };
        Ok(Publisher { port, name: name.to_string(), wake, _t: PhantomData })
    }

    /// Where the run's agents live, if it spans several hosts.
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// A subscriber of `topic`.
    pub fn subscriber<T>(&self, topic: &Topic<T>) -> Result<Subscriber<T>, IpcError> {
        let port =
            self.pubsub(topic.name(), topic.kind())?.subscriber_builder().create().map_err(|e| port_err("subscriber", topic.name(), e))?;
        Ok(Subscriber { port, name: topic.name().to_string(), _t: PhantomData })
    }

    fn reqres(&self, name: &str) -> Result<ReqResFactory, IpcError> {
        let sname = Bus::name(name)?;
        let l = self.limits;
        // The config service (its creator is the orchestrator) serves every agent. A tile's
        // server: a UAV has at most a report and a query outstanding, and keeps clients to a
        // few tiles only (uav-agent `Links`); the server's response segment (and every
        // connection of it) is sized for clients x active requests.
        let (clients, active) = if name == service::config_name() { (l.agents(), 2) } else { (l.uavs + SPARE, 2) };
        retry(|| {
            self.node
                .service_builder(&sname)
                .request_response::<[u8], [u8]>()
                .max_clients(clients)
                .max_servers(2)
                .max_nodes(l.agents() + 2)
                .max_active_requests_per_client(active)
                .max_response_buffer_size(2)
                .enable_safe_overflow_for_requests(false)
                .enable_safe_overflow_for_responses(false)
                .open_or_create()
        })
        .map_err(|e| port_err("request-response service", name, e))
    }

    /// The server of `ep`, its responses sized by the endpoint's bound.
    pub fn server<Req, Resp>(&self, ep: &Endpoint<Req, Resp>) -> Result<Server<Req, Resp>, IpcError> {
        let port = self
            .reqres(ep.name())?
            .server_builder()
            // a response to a client that died is dropped, never waited for
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .initial_max_slice_len(ep.response_len())
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| port_err("server", ep.name(), e))?;
        Ok(Server { port, name: ep.name().into(), _t: PhantomData })
    }

    /// A client of `ep`, its requests sized by the endpoint's bound.
    pub fn client<Req, Resp>(&self, ep: &Endpoint<Req, Resp>) -> Result<Client<Req, Resp>, IpcError> {
        let port = self
            .reqres(ep.name())?
            .client_builder()
            // a request to a server that died (its replacement also gets it) is dropped,
            // never waited for: a UAV must not hang on a dead place agent
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .initial_max_slice_len(ep.request_len())
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| port_err("client", ep.name(), e))?;
        Ok(Client { port, name: ep.name().into(), _t: PhantomData })
    }

    fn event(&self, name: &str) -> Result<EventFactory, IpcError> {
        let sname = Bus::name(name)?;
        let n = self.limits.agents() + 2;
        // The leader's event wakes every follower; every other event has one listener (and
        // room for a replacement).
        let listeners = if name == service::leader_event() { n } else { 4 };
        retry(|| {
            self.node
                .service_builder(&sname)
                .event()
                .event_id_max_value(EVENT_ID_MAX)
                .max_listeners(listeners)
                .max_notifiers(n)
                .max_nodes(n)
                .open_or_create()
        })
        .map_err(|e| port_err("event service", name, e))
    }

    pub fn notifier(&self, name: &str) -> Result<Notifier, IpcError> {
        self.event(name)?.notifier_builder().create().map_err(|e| port_err("notifier", name, e))
    }

    pub fn listener(&self, name: &str) -> Result<Listener, IpcError> {
        self.event(name)?.listener_builder().create().map_err(|e| port_err("listener", name, e))
    }
}

/// Limits of the view services (`service::view`, `view_fields`, `view_event`): fixed, not
/// from the run's size, so a watcher that comes before the orchestrator creates them with
/// the same limits. A few watchers; frames are lossy (safe overflow, `DiscardData`).
pub const VIEW_WATCHERS: usize = 4;
/// Frames a watcher's subscriber holds before the oldest is overwritten.
pub const VIEW_BUFFER: usize = 128;

/// The largest event id of every event service: the run notifies only the default id 0. A
/// listener's drain swaps every counter from 0 to this one (iceoryx2's default of 255 made
/// that 256 atomic swaps on every wake-up, 4 % of a UAV's CPU).
pub const EVENT_ID_MAX: usize = 0;

impl Bus {
    fn view_pubsub(&self, name: &str) -> Result<PubSubFactory, IpcError> {
        let sname = Self::name(name)?;
        let buffer = if name == service::view_frames_any().name() { VIEW_BUFFER } else { 2 };
        retry(|| {
            self.node
                .service_builder(&sname)
                .publish_subscribe::<[u8]>()
                .max_publishers(2)
                .max_subscribers(VIEW_WATCHERS)
                .max_nodes(VIEW_WATCHERS + 4)
                .subscriber_max_buffer_size(buffer)
                .subscriber_max_borrowed_samples(1)
                .history_size(0)
                .enable_safe_overflow(true)
                .open_or_create()
        })
        .map_err(|e| port_err("publish-subscribe service", name, e))
    }

    /// The orchestrator's publisher of a view topic: never blocks, whatever the watchers do
    /// (a full buffer drops that watcher's oldest).
    pub fn view_publisher<T: Serialize>(&self, topic: &Topic<T>) -> Result<Publisher<T>, IpcError> {
        let port = self
            .view_pubsub(topic.name())?
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .initial_max_slice_len(topic.max_len())
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| port_err("publisher", topic.name(), e))?;
        Ok(Publisher { port, name: topic.name().to_string(), wake: None, _t: PhantomData })
    }

    /// A watcher's subscriber of a view topic.
    pub fn view_subscriber<T>(&self, topic: &Topic<T>) -> Result<Subscriber<T>, IpcError> {
        let port = self.view_pubsub(topic.name())?.subscriber_builder().create().map_err(|e| port_err("subscriber", topic.name(), e))?;
        Ok(Subscriber { port, name: topic.name().to_string(), _t: PhantomData })
    }

    fn view_event_service(&self) -> Result<EventFactory, IpcError> {
        let name = service::view_event();
        let sname = Self::name(&name)?;
        retry(|| {
            self.node
                .service_builder(&sname)
                .event()
                .event_id_max_value(EVENT_ID_MAX)
                .max_listeners(VIEW_WATCHERS)
                .max_notifiers(2)
                .max_nodes(VIEW_WATCHERS + 4)
                .open_or_create()
        })
        .map_err(|e| port_err("event service", &name, e))
    }

    /// The orchestrator's notifier of `service::view_event`.
    pub fn view_notifier(&self) -> Result<Notifier, IpcError> {
        self.view_event_service()?.notifier_builder().create().map_err(|e| port_err("notifier", &service::view_event(), e))
    }

    /// A watcher's listener of `service::view_event`.
    pub fn view_listener(&self) -> Result<Listener, IpcError> {
        self.view_event_service()?.listener_builder().create().map_err(|e| port_err("listener", &service::view_event(), e))
    }
}

/// `open_or_create` can fail while another process creates or cleans up the same service
/// at the same moment (upstream #1578, #1584): retry a few times.
fn retry<T, E: std::fmt::Debug>(mut f: impl FnMut() -> Result<T, E>) -> Result<T, E> {
    let mut last = None;
    for i in 0..40 {
        match f() {
            Ok(v) => return Ok(v),
            Err(e) => {
                last = Some(e);
                std::thread::sleep(Duration::from_millis(5 * (i + 1).min(10)));
            }
        }
    }
    Err(last.expect("at least one attempt"))
}

thread_local! {
    /// The encoding buffer of this thread's senders (see [`crate::encode_into`]).
    static ENCODED: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Call `f` with `body` encoded for run `run`, in this thread's reused buffer.
fn with_encoded<T: Serialize, R>(run: u64, body: &T, f: impl FnOnce(&[u8]) -> R) -> R {
    ENCODED.with(|b| {
        let mut b = b.borrow_mut();
        crate::encode_into(run, body, &mut b);
        f(&b)
    })
}

/// A publisher of `T` (one copy into shared memory per message).
pub struct Publisher<T> {
    port: RawPub,
    name: String,
    /// This host's gateway, when the topic has subscribers on another host.
    wake: Option<Notifier>,
    _t: PhantomData<fn(&T)>,
}

impl<T> Publisher<T> {
    fn send_encoded<U: Serialize>(&self, run: u64, body: &U) -> Result<usize, IpcError> {
        with_encoded(run, body, |bytes| self.send_bytes(bytes))
    }

    /// Publish `bytes` as they are (a gateway forwarding a sample); returns the receivers.
    pub fn send_bytes(&self, bytes: &[u8]) -> Result<usize, IpcError> {
        let s = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        let n = s.write_from_slice(bytes).send().map_err(|e| port_err("send", &self.name, e))?;
        if let Some(w) = &self.wake {
            notify(w);
        }
        Ok(n)
    }
}

impl<T: Serialize> Publisher<T> {
    /// Publish `body`; returns the number of receivers.
    pub fn send(&self, run: u64, body: &T) -> Result<usize, IpcError> {
        self.send_encoded(run, body)
    }
}

impl<T> Publisher<T> {
    /// Deliver the history to subscribers that joined since the last send.
    pub fn update_connections(&self) {
        use iceoryx2::port::update_connections::UpdateConnections;
        let _ = self.port.update_connections();
    }
}

impl Publisher<crate::Stamped<crate::ToNeighbours<'static>>> {
    /// [`Publisher::send`] for a neighbour message whose strips borrow from a buffer.
    pub fn send_exchange(&self, run: u64, body: &crate::Stamped<crate::ToNeighbours<'_>>) -> Result<usize, IpcError> {
        self.send_encoded(run, body)
    }
}

/// A subscriber of `T`.
pub struct Subscriber<T> {
    port: RawSub,
    name: String,
    _t: PhantomData<fn() -> T>,
}

impl<T> Subscriber<T> {
    /// Call `f` with the payload of every sample (for message types that borrow from it,
    /// decoded by the caller as `T` with their lifetime).
    pub fn for_each_sample(&self, mut f: impl FnMut(&[u8])) -> Result<(), IpcError> {
        self.for_each_sample_from(|_, bytes| f(bytes))
    }

    /// [`Subscriber::for_each_sample`], with the publisher each sample came from.
    pub fn for_each_sample_from(&self, mut f: impl FnMut(PublisherId, &[u8])) -> Result<(), IpcError> {
        loop {
            match self.port.receive() {
                Ok(Some(sample)) => f(sample.origin(), sample.payload()),
                Ok(None) => return Ok(()),
                Err(e) => return Err(port_err("receive", &self.name, e)),
            }
        }
    }
}

impl<T: DeserializeOwned> Subscriber<T> {
    /// Every sample waiting, decoded; failures are returned for counting, never applied.
    pub fn drain(&self, run: u64, out: &mut Vec<Result<T, WireError>>) -> Result<(), IpcError> {
        self.for_each_sample(|bytes| out.push(decode(run, bytes)))
    }
}

/// A client of requests `Req` answered by `Resp`.
pub struct Client<Req, Resp> {
    port: RawClient,
    name: std::sync::Arc<str>,
    _t: PhantomData<fn(&Req) -> Resp>,
}

impl<Req: Serialize, Resp> Client<Req, Resp> {
    /// Send a request; drop the [`Reply`] for fire-and-forget.
    pub fn request(&self, run: u64, body: &Req) -> Result<Reply<Resp>, IpcError> {
        let pending = with_encoded(run, body, |bytes| {
            let r = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
            r.write_from_slice(bytes).send().map_err(|e| port_err("request", &self.name, e))
        })?;
        Ok(Reply { pending, name: self.name.clone(), _t: PhantomData })
    }
}

impl<Req, Resp> Client<Req, Resp> {
    /// Send `bytes` as they are (a gateway forwarding a request).
    pub fn request_bytes(&self, bytes: &[u8]) -> Result<Reply<Raw>, IpcError> {
        let r = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        let pending = r.write_from_slice(bytes).send().map_err(|e| port_err("request", &self.name, e))?;
        Ok(Reply { pending, name: self.name.clone(), _t: PhantomData })
    }

    /// Send `bytes` as they are, whatever they hold (for tests of what a server does with a
    /// malformed request); the reply is dropped.
    pub fn request_raw(&self, bytes: &[u8]) -> Result<(), IpcError> {
        let r = self.port.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        drop(r.write_from_slice(bytes).send().map_err(|e| port_err("request", &self.name, e))?);
        Ok(())
    }
}

/// The pending answer to one request.
pub struct Reply<Resp> {
    pending: RawPending,
    name: std::sync::Arc<str>,
    _t: PhantomData<fn() -> Resp>,
}

impl<Resp> Reply<Resp> {
    /// Call `f` with each response that has arrived, as bytes; returns how many.
    pub fn receive_bytes(&self, mut f: impl FnMut(&[u8])) -> Result<usize, IpcError> {
        let mut n = 0;
        while let Some(r) = self.pending.receive().map_err(|e| port_err("receive", &self.name, e))? {
            f(r.payload());
            n += 1;
        }
        Ok(n)
    }

    /// False once the server let the request go (answered or not) or is gone.
    pub fn is_connected(&self) -> bool {
        self.pending.is_connected()
    }
}

impl<Resp: DeserializeOwned> Reply<Resp> {
    /// The next response that has arrived, decoded (a failure is returned for counting).
    pub fn receive(&self, run: u64) -> Result<Option<Result<Resp, WireError>>, IpcError> {
        match self.pending.receive().map_err(|e| port_err("receive", &self.name, e))? {
            Some(r) => Ok(Some(decode(run, r.payload()))),
            None => Ok(None),
        }
    }
}

/// A server of requests `Req` answered by `Resp`.
pub struct Server<Req, Resp> {
    port: RawServer,
    name: std::sync::Arc<str>,
    _t: PhantomData<fn(Req) -> Resp>,
}

impl<Req: DeserializeOwned, Resp> Server<Req, Resp> {
    /// The next request waiting, decoded (a failure is returned for counting), with the
    /// handle to answer it.
    pub fn receive(&self, run: u64) -> Result<Option<Incoming<Req, Resp>>, IpcError> {
        match self.port.receive().map_err(|e| port_err("receive", &self.name, e))? {
            Some(active) => {
                let req = decode(run, active.payload());
                Ok(Some((req, Request { active, name: self.name.clone(), _t: PhantomData })))
            }
            None => Ok(None),
        }
    }
}

impl<Req, Resp> Server<Req, Resp> {
    /// The next request waiting, undecoded (a gateway forwarding it).
    pub fn receive_raw(&self) -> Result<Option<Request<Resp>>, IpcError> {
        Ok(self.port.receive().map_err(|e| port_err("receive", &self.name, e))?.map(|active| Request {
            active,
            name: self.name.clone(),
            _t: PhantomData,
        }))
    }
}

/// A request as a server receives it: decoded (or why not), and the handle to answer it.
pub type Incoming<Req, Resp> = (Result<Req, WireError>, Request<Resp>);

/// A received request, to be answered (or dropped: a report is never answered).
pub struct Request<Resp> {
    active: RawActive,
    name: std::sync::Arc<str>,
    _t: PhantomData<fn(&Resp)>,
}

impl<Resp: Serialize> Request<Resp> {
    pub fn respond(&self, run: u64, body: &Resp) -> Result<(), IpcError> {
        with_encoded(run, body, |bytes| self.respond_bytes(bytes))
    }
}

impl<Resp> Request<Resp> {
    /// Answer with `bytes` as they are (a gateway forwarding a response).
    pub fn respond_bytes(&self, bytes: &[u8]) -> Result<(), IpcError> {
        let r = self.active.loan_slice_uninit(bytes.len()).map_err(|e| port_err("loan", &self.name, e))?;
        r.write_from_slice(bytes).send().map_err(|e| port_err("respond", &self.name, e))
    }

    /// The request's bytes.
    pub fn payload(&self) -> &[u8] {
        self.active.payload()
    }

    /// The client that sent it.
    pub fn origin(&self) -> ClientId {
        self.active.origin()
    }

    /// False once the client let the request go.
    pub fn is_connected(&self) -> bool {
        self.active.is_connected()
    }
}

/// Put the calling thread under `policy` (`SCHED_FIFO` at priority 1). Every agent sets it
/// for itself from its [`crate::RunConfig`] once it has said it is ready, so that agents a
/// launch script starts get it too, and start-up (creating and opening services, with
/// iceoryx2's short spins on other processes) runs under the policy the agent was started
/// with. Real time is set with `SCHED_RESET_ON_FORK`: the children of a real-time process
/// start unprivileged (the orchestrator's replacements) and raise themselves when ready.
pub fn set_sched(policy: crate::Sched) -> Result<(), IpcError> {
    let (p, prio) = match policy {
        crate::Sched::Other => (libc::SCHED_OTHER, 0),
        crate::Sched::Batch => (libc::SCHED_BATCH, 0),
        crate::Sched::Fifo => (libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, 1),
    };
    let param = libc::sched_param { sched_priority: prio };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param for the call.
    // A policy already in force is not set again (`--sched other` needs no system call).
    let in_force = unsafe { libc::sched_getscheduler(0) } == p && policy != crate::Sched::Fifo;
    if in_force || unsafe { libc::sched_setscheduler(0, p, &param) } == 0 {
        return Ok(());
    }
    let e = std::io::Error::last_os_error();
    let hint = match (policy, e.raw_os_error()) {
        (crate::Sched::Fifo, Some(libc::EPERM)) => " (real-time needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least 1, see `ulimit -r`)",
        _ => "",
    };
    Err(IpcError::Sched { policy: policy.name(), why: e.to_string(), hint })
}

/// Lower the calling thread's nice value to `nice` (a higher share of the CPU against the
/// run's agents), if this process may (`CAP_SYS_NICE`); whether it did. Linux keeps a nice
/// value per thread.
pub fn raise_this_thread(nice: i32) -> bool {
    // SAFETY: gettid has no preconditions; setpriority with PRIO_PROCESS and a thread id
    // changes that thread's nice value only.
    unsafe {
        let tid = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, nice) == 0
    }
}

/// Whether this process may put itself under `policy` (asked on a short-lived thread of its
/// own, since the policy is per thread: nothing of the caller changes).
pub fn may_use(policy: crate::Sched) -> bool {
    std::thread::spawn(move || {
        let ok = set_sched(policy).is_ok();
        let _ = set_sched(crate::Sched::Other);
        ok
    })
    .join()
    .unwrap_or(false)
}

/// The scheduling policy process `pid` runs under, from `/proc/PID/stat` (field 41).
pub fn sched_of(pid: u32) -> Option<crate::Sched> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // fields after the command (which may hold spaces) start at field 3
    let rest = s.rsplit_once(") ")?.1;
    crate::Sched::from_linux(rest.split_whitespace().nth(41 - 3)?.parse().ok()?)
}

/// Wake the listener behind `n`.
pub fn notify(n: &Notifier) {
    // A notify can only fail if the service is gone; the receiver's timeout covers that.
    let _ = n.notify();
}

/// Drain a listener's pending events without blocking.
pub fn drain_events(l: &Listener) {
    let _ = l.try_wait(|_| {});
}

/// The exclusive right to run `run_name`: an advisory lock (`flock`) on
/// `/tmp/iceoryx2/locks/<prefix>lock`, which the kernel releases when the holder dies, so a
/// name freed by a SIGKILL can be reused at once. The file is never removed (removing a
/// lock file races with the next locker); [`remove_run_files`] does not touch it.
pub struct RunLock {
    _file: std::fs::File,
}

impl RunLock {
    pub fn acquire(run_name: &str) -> Result<RunLock, IpcError> {
        use std::os::fd::AsRawFd;
        let dir = Path::new("/tmp/iceoryx2/locks");
        let path = dir.join(format!("{}lock", service::iox_prefix(run_name)));
        let err = |detail: String| IpcError::Port { what: "run lock", name: path.display().to_string(), detail };
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
        let file = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path).map_err(|e| err(e.to_string()))?;
        // SAFETY: flock on a descriptor this function owns.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            return Err(IpcError::RunInUse { run: run_name.to_string() });
        }
        Ok(RunLock { _file: file })
    }
}

/// An agent that found no orchestrator for `run_name` leaves nothing behind: if no live run
/// holds the name (its [`RunLock`] can be taken), the files its own node made are removed.
/// Call after the agent's [`Bus`] is dropped.
pub fn tidy_after_no_orchestrator(run_name: &str) {
    if let Ok(_lock) = RunLock::acquire(run_name) {
        remove_run_files(run_name);
    }
}

/// Remove every file of run `run_name` from `/dev/shm` and the iceoryx2 root ([`ROOT_PATH`]). Call only when no
/// process of the run is alive. Returns the number of files removed.
pub fn remove_run_files(run_name: &str) -> usize {
    let prefix = service::iox_prefix(run_name);
    let mut n = 0;
    let mut rm_prefixed = |dir: &Path| {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) && std::fs::remove_file(e.path()).is_ok() {
                    n += 1;
                }
            }
        }
    };
    rm_prefixed(Path::new("/dev/shm"));
    // host 0's root, and every other host's (`namespace`): their files carry the run's
    // prefix too
    let mut roots = vec![std::path::PathBuf::from(ROOT_PATH)];
    if let Ok(rd) = std::fs::read_dir(ROOT_PATH) {
        roots.extend(
            rd.flatten().map(|e| e.path()).filter(|p| p.is_dir() && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('h'))),
        );
    }
    for root in &roots {
        rm_prefixed(root);
        rm_prefixed(&root.join("services"));
        rm_prefixed(&root.join("nodes"));
        if let Ok(rd) = std::fs::read_dir(root.join("nodes")) {
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    rm_prefixed(&p);
                    let _ = std::fs::remove_dir(&p); // only if now empty
                }
            }
        }
    }
    n
}

/// The run's files in `/dev/shm`: their number, the memory they occupy (allocated
/// blocks) and their mapped size (most of which is never touched).
pub fn shm_usage(run_name: &str) -> (usize, u64, u64) {
    use std::os::unix::fs::MetadataExt;
    let prefix = service::iox_prefix(run_name);
    let (mut files, mut used, mut mapped) = (0, 0, 0);
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                files += 1;
                if let Ok(m) = e.metadata() {
                    used += m.blocks() * 512;
                    mapped += m.len();
                }
            }
        }
    }
    (files, used, mapped)
}

/// How many iceoryx2 services, ports and connections run `run_name` has now, counted from
/// the files iceoryx2 keeps for them: a `.service` file per service and a `.port_tag` per
/// port under [`ROOT_PATH`], a `.connection` segment per sender-receiver pair of ports in
/// `/dev/shm`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Census {
    pub services: u64,
    pub ports: u64,
    pub connections: u64,
}

pub fn census(run_name: &str) -> Census {
    let prefix = service::iox_prefix(run_name);
    let mut c = Census::default();
    let mut dirs = vec![std::path::PathBuf::from(ROOT_PATH), std::path::PathBuf::from("/dev/shm")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().starts_with(ROOT_PATH) && e.file_type().is_ok_and(|t| t.is_dir()) {
                dirs.push(e.path());
            }
            if !name.starts_with(&prefix) {
                continue;
            }
            match name.rsplit('.').next() {
                Some("service") => c.services += 1,
                Some("port_tag") => c.ports += 1,
                Some("connection") => c.connections += 1,
                _ => {}
            }
        }
    }
    c
}

/// The environment variable that carries a run's secret from its launcher to its agents.
pub const TOKEN_VAR: &str = "SWARM_RUN_TOKEN";

/// This process's run token: `SWARM_RUN_TOKEN`, or 0 (no launcher gave one: an impostor).
pub fn run_token() -> u64 {
    std::env::var(TOKEN_VAR).ok().and_then(|v| v.trim().parse().ok()).unwrap_or(0)
}

/// A fresh run token (never 0), from the kernel's random source.
pub fn new_run_token() -> u64 {
    use std::io::Read;
    let mut b = [0u8; 8];
    let ok = std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut b)).is_ok();
    let t = if ok { u64::from_le_bytes(b) } else { (std::process::id() as u64) << 32 ^ Instant::now().elapsed().as_nanos() as u64 };
    t.max(1)
}

/// Say hello to the orchestrator of the bus's run and receive the run's configuration.
/// The config service has no event of its own, so this start-up exchange polls with
/// growing naps (at most 20 ms); it happens once per process.
/// The client is returned for [`announce_ready`].
pub fn fetch_config(
    bus: &Bus,
    role: crate::Role,
    wait: Duration,
) -> Result<(crate::RunConfig, Client<crate::Hello, crate::RunConfig>), IpcError> {
    let client = bus.config_client(wait)?;
    let hello = crate::Hello { role, pid: std::process::id(), ready: false, token: run_token() };
    let mut reply = client.request(bus.run, &hello)?;
    let start = Instant::now();
    let mut sent = start;
    let mut nap = Duration::from_micros(200);
    loop {
        match reply.receive(bus.run)? {
            // iceoryx2 delivers a response by connection slot, and a slot of an agent that
            // died can be this one's by now (docs/upstream-iceoryx2-response-slot.md): a
            // restarted UAV's configuration, meant for another, is dropped and asked again
            Some(Ok(cfg)) if !configures(&cfg, role) => {
                tracing::warn!(?role, resume = ?cfg.resume.map(|(step, s)| (step, s.uav)), "dropped a configuration meant for another agent");
            }
            Some(cfg) => {
                drop(reply);
                return Ok((cfg?, client));
            }
            None => {}
        }
        if start.elapsed() > wait {
            return Err(IpcError::Timeout { name: service::config_name().into(), waited: start.elapsed() });
        }
        // The service exists before the orchestrator's server port does: a hello sent in
        // between reaches nobody. Unanswered, it is sent again (the orchestrator answers a
        // repeated hello of the same process like the first).
        if sent.elapsed() > HELLO_RESEND {
            drop(reply);
            reply = client.request(bus.run, &hello)?;
            sent = Instant::now();
        }
        std::thread::sleep(nap);
        nap = (nap * 2).min(Duration::from_millis(20));
    }
}

/// Whether `cfg` can be the answer to `role`'s hello: a UAV resumes only its own state.
fn configures(cfg: &crate::RunConfig, role: crate::Role) -> bool {
    match (role, cfg.resume) {
        (crate::Role::Uav(k), Some((_, state))) => state.uav == k,
        _ => true,
    }
}

/// How long a hello waits for its answer before it is sent again.
const HELLO_RESEND: Duration = Duration::from_millis(500);

/// Tell the orchestrator that every port of this agent is open.
pub fn announce_ready(client: &Client<crate::Hello, crate::RunConfig>, bus: &Bus, role: crate::Role) -> Result<(), IpcError> {
    drop(client.request(bus.run, &crate::Hello { role, pid: std::process::id(), ready: true, token: run_token() })?);
    Ok(())
}

/// What every process of a run does first: [`ignore_stray_signals`], then tracing to
/// stderr filtered by `RUST_LOG` (default: warnings, and iceoryx2's own log only for errors).
pub fn process_setup() {
    ignore_stray_signals();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn,iceoryx2_bb_loggers=error".into()))
        .with_writer(std::io::stderr)
        .init();
}

/// Only SIGINT and SIGTERM end a run: ignore the signals whose default action would
/// terminate a process but that nobody means as "stop the run" (SIGUSR1, SIGUSR2). Stop and
/// continue (Ctrl-Z, `fg`) and SIGURG keep their defaults, which pause or do nothing. Call it
/// first thing in `main`; agents inherit it across `exec`.
pub fn ignore_stray_signals() {
    for sig in [libc::SIGUSR1, libc::SIGUSR2] {
        // SAFETY: setting a signal's disposition to SIG_IGN has no memory-safety preconditions.
        unsafe {
            libc::signal(sig, libc::SIG_IGN);
        }
    }
}

/// End this process with SIGKILL, as a crash would (planned failures).
pub fn kill_self() -> ! {
    // SAFETY: sending a signal to ourselves has no memory-safety preconditions.
    unsafe {
        libc::kill(libc::getpid(), libc::SIGKILL);
    }
    std::process::abort()
}

/// Whether process `pid` is alive: it exists (signal 0 probes without sending anything)
/// and is not a zombie. A killed process its parent has not reaped yet still answers
/// signal 0; its agents must see it as gone, or they outlive it for as long as its parent
/// waits, holding the pipes they inherited from it.
pub fn process_alive(pid: u32) -> bool {
    // SAFETY: kill with signal 0 only checks for existence and permission.
    if unsafe { libc::kill(pid as i32, 0) } != 0 {
        return false;
    }
    // the state follows the command name, which may itself hold ") "
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| s.rsplit_once(") ").is_some_and(|(_, rest)| !rest.starts_with(['Z', 'X'])))
        .unwrap_or(false)
}

/// A watch on one other process (an agent's orchestrator): a pidfd, which turns readable
/// once the process has exited, reaped or not. Asking it is one `poll` with no timeout,
/// where [`process_alive`] opens and parses `/proc/<pid>/stat` (that was about 1 % of a
/// swarm-200 run's CPU at 8x8, on every agent's tick); and it cannot be fooled by the pid
/// being reused. Where pidfds are not available it falls back to [`process_alive`].
pub struct ProcessWatch {
    pid: u32,
    fd: Option<std::os::fd::OwnedFd>,
}

impl ProcessWatch {
    /// Watch `pid`, which should be alive now (a pid that is already gone is reported gone).
    pub fn new(pid: u32) -> ProcessWatch {
        // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
        let raw = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
        let fd = (raw >= 0).then(|| {
            use std::os::fd::FromRawFd;
            // SAFETY: the descriptor was just returned to us and nothing else owns it.
            unsafe { std::os::fd::OwnedFd::from_raw_fd(raw as i32) }
        });
        ProcessWatch { pid, fd }
    }

    /// Whether the process still runs (not exited, not a zombie).
    pub fn alive(&self) -> bool {
        use std::os::fd::AsRawFd;
        let Some(fd) = &self.fd else { return process_alive(self.pid) };
        let mut p = libc::pollfd { fd: fd.as_raw_fd(), events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd, no timeout.
        let n = unsafe { libc::poll(&mut p, 1, 0) };
        match n {
            0 => true,
            1.. => false,
            // EINTR and the like: ask the slow way rather than guess
            _ => process_alive(self.pid),
        }
    }
}

/// The interval every process's [`Waiter`] also wakes on: it checks that the orchestrator
/// lives, heals a listener that missed a wake-up and re-examines every port, so a wake-up
/// that went missing costs at most this long.
pub const AGENT_TICK: Duration = Duration::from_millis(100);

/// The longest an agent's tick grows to while nothing but ticks wakes it (a paused or
/// stalled run): each idle tick doubles the interval up to this, and any notification
/// brings it back to [`AGENT_TICK`]. 164 idle agents ticking every 100 ms cost 14 % of a
/// core; with this backoff 6-8 % (measured). A lost wake-up happens while a process waits for
/// traffic that just started, so its tick is short then.
pub const IDLE_TICK: Duration = Duration::from_secs(1);

/// What ended one wait of a [`Waiter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A notification arrived (and was drained), or a signal other than SIGINT/SIGTERM
    /// interrupted the wait (SIGTSTP, SIGCONT, SIGUSR1, ...: they never end a run).
    Activity,
    /// The interval fired.
    Tick,
    /// SIGINT or SIGTERM: the process should end.
    Terminate,
}

/// Counters of a [`Waiter`], cumulative since it was made.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WaitStats {
    /// Returns from the wait (notifications, signals and ticks).
    pub wakeups: u64,
    /// Of which the interval fired.
    pub ticks: u64,
    /// Lost wake-ups a tick made up for: listeners found on a tick with notifications
    /// pending but a file descriptor that was not readable (the lost wake-up of upstream
    /// iceoryx2, see `docs/upstream-iceoryx2-event-race.md`, healed by draining them; none
    /// with the patched `iceoryx2-cal` of this workspace), and ticks without any notification
    /// on which the process found work ([`Flow::Progressed`]).
    pub healed: u64,
    /// Wall-clock time the process spent stopped or starved (SIGSTOP, Ctrl-Z, a machine too
    /// busy to run it): every gap between two returns beyond two ticks. Timeouts subtract
    /// it, so a paused run resumes rather than fails.
    pub paused: Duration,
    /// The tick interval in force: the base tick, or longer while only ticks wake the process
    /// ([`Waiter::with_idle_backoff`]).
    pub interval: Duration,
}

/// How a process sleeps: one `ppoll` over its listeners' descriptors, its doorbell and the
/// termination pipe, with an interval tick. Every process of the run waits only here.
///
/// Not iceoryx2's `WaitSet`: over the one or two listeners a process has, the WaitSet cost a
/// `Vec` allocation and an `fcntl` per fired descriptor on every wake-up (about 3 % of a place
/// agent's time, more of a UAV's), and its signal handling is replaced by [`termination_pipe`].
///
/// Each wake drains the listeners whose descriptor fired (else the next poll would return at
/// once). Each tick also drains every other listener and counts those that held notifications
/// without a readable descriptor ([`WaitStats::healed`]): a listener left in that state by
/// the upstream race would never wake the process again, so this bounds what any lost
/// wake-up costs to one tick, whatever the iceoryx2 build.
pub struct Waiter {
    listeners: Vec<Listener>,
    /// Rung by other threads of the process (a gateway's Zenoh callbacks).
    doorbell: Option<std::sync::Arc<Doorbell>>,
    tick: Duration,
    /// How far idle ticks may stretch the interval (`tick`: never).
    idle_tick: Duration,
    stats: WaitStats,
    last_return: Instant,
}

/// What the callback of [`Waiter::run`] asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Wait again.
    Continue,
    /// Wait again; this wake-up moved the process on. After a tick that no notification came
    /// with, that is work no event announced (a wake-up lost somewhere): it is counted in
    /// [`WaitStats::healed`], and the tick stays short rather than backing off.
    Progressed,
    Stop,
}

impl Waiter {
    /// A waiter over `listeners`; from now on SIGINT and SIGTERM end its [`Waiter::run`]
    /// (see [`termination_pipe`]) instead of the process.
    pub fn new(listeners: Vec<Listener>, tick: Duration) -> Result<Waiter, IpcError> {
        termination_pipe()?;
        Ok(Waiter { listeners, doorbell: None, tick, idle_tick: tick, stats: WaitStats::default(), last_return: Instant::now() })
    }

    /// Also wake when `bell` is rung (from any thread).
    pub fn with_doorbell(mut self, bell: std::sync::Arc<Doorbell>) -> Waiter {
        self.doorbell = Some(bell);
        self
    }

    /// Let the interval double on every tick that found nothing to do, up to `max`, and fall
    /// back to the base tick on the next notification (agents; see [`IDLE_TICK`]).
    pub fn with_idle_backoff(mut self, max: Duration) -> Waiter {
        self.idle_tick = max.max(self.tick);
        self
    }

    pub fn stats(&self) -> WaitStats {
        self.stats
    }

    /// Call `on_wake` once at once, then after every wake, until it returns
    /// [`Flow::Stop`] or an error, or SIGINT/SIGTERM arrives (then `Ok(Wake::Terminate)`;
    /// otherwise `Ok(Wake::Activity)`).
    pub fn run<E: From<IpcError>>(&mut self, mut on_wake: impl FnMut(Wake, &WaitStats) -> Result<Flow, E>) -> Result<Wake, E> {
        self.run_fired(|wake, stats, _| on_wake(wake, stats))
    }

    /// [`Waiter::run`], telling the callback which listeners (in the order given to
    /// [`Waiter::new`]) held notifications since the last call.
    pub fn run_fired<E: From<IpcError>>(
        &mut self,
        mut on_wake: impl FnMut(Wake, &WaitStats, &[bool]) -> Result<Flow, E>,
    ) -> Result<Wake, E> {
        use iceoryx2::prelude::FileDescriptorBased;
        let pollfd = |fd: i32| libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        // SAFETY (native_handle): the descriptors belong to listeners and a doorbell this
        // waiter holds for the whole call; poll only reads them.
        let mut fds: Vec<libc::pollfd> = self.listeners.iter().map(|l| pollfd(unsafe { l.file_descriptor().native_handle() })).collect();
        let bell_at = self.doorbell.as_ref().map(|b| {
            fds.push(pollfd(b.raw));
            fds.len() - 1
        });
        let term_at = fds.len();
        fds.push(pollfd(termination_pipe()?));
        let mut fired = vec![false; self.listeners.len()];
        let mut wake = Wake::Activity;
        // The tick comes every `interval` whatever else wakes the process (the orchestrator's
        // supervision and every liveness check depend on it); `interval` grows while the
        // ticks find no notification in between, and shrinks back at the first one.
        let mut interval = self.tick;
        let mut next_tick = Instant::now() + interval;
        let mut active = false;
        // the last wake-up was a tick that no notification came with
        let mut bare_tick = false;
        loop {
            match on_wake(wake, &self.stats, &fired)? {
                Flow::Stop => return Ok(Wake::Activity),
                Flow::Progressed if bare_tick => {
                    // work that no notification announced: keep the tick short while it
                    // is what moves this process on
                    self.stats.healed += 1;
                    active = true;
                    interval = self.tick;
                    next_tick = next_tick.min(Instant::now() + interval);
                }
                Flow::Progressed | Flow::Continue => {}
            }
            fired.iter_mut().for_each(|f| *f = false);
            let timeout = next_tick.saturating_duration_since(Instant::now());
            let ts = libc::timespec { tv_sec: timeout.as_secs() as libc::time_t, tv_nsec: timeout.subsec_nanos() as libc::c_long };
            fds.iter_mut().for_each(|p| p.revents = 0);
            // SAFETY: `fds` is a valid array of pollfds for its length; no signal mask is
            // changed (null), so this is poll with a nanosecond timeout.
            let r = unsafe { libc::ppoll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, &ts, std::ptr::null()) };
            // EINTR: some signal. SIGINT/SIGTERM show in the termination pipe; any other
            // signal (SIGTSTP, SIGCONT, ...) must not end the run.
            let interrupted = r < 0;
            if interrupted {
                let e = std::io::Error::last_os_error();
                if e.raw_os_error() != Some(libc::EINTR) {
                    return Err(port_err("waiter", "ppoll", e).into());
                }
            }
            if let Some(bad) = fds.iter().find(|p| p.revents & libc::POLLNVAL != 0) {
                return Err(port_err("waiter", "ppoll", format!("descriptor {} is not open", bad.fd)).into());
            }
            let ready = |i: usize| !interrupted && fds[i].revents != 0;
            if ready(term_at) {
                return Ok(Wake::Terminate);
            }
            let now = Instant::now();
            let gap = now.duration_since(self.last_return);
            if gap > 2 * interval {
                self.stats.paused += gap - 2 * interval;
            }
            let bell_rang = bell_at.is_some_and(ready);
            if let (true, Some(b)) = (bell_rang, &self.doorbell) {
                b.drain();
            }
            for (i, f) in fired.iter_mut().enumerate() {
                *f = ready(i);
            }
            let ticked = now >= next_tick;
            for (l, f) in self.listeners.iter().zip(fired.iter_mut()) {
                if *f {
                    drain_events(l);
                } else if ticked && drain_stuck(l) {
                    self.stats.healed += 1;
                    *f = true;
                }
            }
            let notified = fired.contains(&true) || bell_rang;
            if notified {
                active = true;
                if interval > self.tick {
                    interval = self.tick;
                    next_tick = next_tick.min(now + interval);
                }
            }
            bare_tick = ticked && !notified;
            if ticked {
                interval = if active { self.tick } else { (interval * 2).min(self.idle_tick) };
                next_tick = now + interval;
                active = false;
                self.stats.ticks += 1;
            }
            self.last_return = now;
            self.stats.wakeups += 1;
            self.stats.interval = interval;
            wake = if ticked { Wake::Tick } else { Wake::Activity };
        }
    }
}

/// The read end of the process's termination pipe, made on first use: from then on SIGINT
/// and SIGTERM no longer end the process at once but write a byte into the pipe, which every
/// [`Waiter`] polls and which is never drained, so the request stays visible to each later
/// wait. The write is all the handler does (async-signal-safe), and a signal that arrives
/// between two polls is seen by the next one: none is lost, whichever thread takes it.
pub fn termination_pipe() -> Result<i32, IpcError> {
    static PIPE: std::sync::OnceLock<Result<i32, String>> = std::sync::OnceLock::new();
    static WRITE_END: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(-1);
    extern "C" fn on_termination(_: libc::c_int) {
        let fd = WRITE_END.load(std::sync::atomic::Ordering::Relaxed);
        if fd >= 0 {
            let byte = 1u8;
            // SAFETY: write(2) is async-signal-safe; one byte from a valid local. A full
            // pipe (EAGAIN) means the request is already visible.
            unsafe { libc::write(fd, (&byte as *const u8).cast(), 1) };
        }
    }
    let made = PIPE.get_or_init(|| {
        let mut ends = [0i32; 2];
        // SAFETY: pipe2 writes two descriptors into a valid array of two.
        if unsafe { libc::pipe2(ends.as_mut_ptr(), libc::O_NONBLOCK | libc::O_CLOEXEC) } != 0 {
            return Err(std::io::Error::last_os_error().to_string());
        }
        WRITE_END.store(ends[1], std::sync::atomic::Ordering::Relaxed);
        for sig in [libc::SIGINT, libc::SIGTERM] {
            // SAFETY: a zeroed sigaction with a handler that only calls write(2); no
            // SA_RESTART, so a blocking call in progress returns EINTR.
            unsafe {
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_termination as extern "C" fn(libc::c_int) as libc::sighandler_t;
                libc::sigemptyset(&mut sa.sa_mask);
                if libc::sigaction(sig, &sa, std::ptr::null_mut()) != 0 {
                    return Err(std::io::Error::last_os_error().to_string());
                }
            }
        }
        Ok(ends[0])
    });
    made.clone().map_err(|detail| IpcError::Port { what: "waiter", name: "termination pipe".into(), detail })
}

/// Drain a listener that did not fire; true if it held notifications although its
/// descriptor was not readable, and still is not a moment later (the stuck state of the
/// upstream race). A notifier caught between setting its bit and sending its byte looks the
/// same for a few microseconds: its byte arrives during the pause, and it is not counted.
fn drain_stuck(l: &Listener) -> bool {
    use iceoryx2::prelude::FileDescriptorBased;
    // SAFETY: the descriptor belongs to `l`, which outlives this call; poll only reads it.
    let fd = unsafe { l.file_descriptor().native_handle() };
    let readable = || {
        let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd, timeout 0 (never blocks).
        unsafe { libc::poll(&mut p, 1, 0) > 0 && p.revents & libc::POLLIN != 0 }
    };
    let was_readable = readable();
    let mut n = 0u64;
    let _ = l.try_wait(|_| n += 1);
    if was_readable || n == 0 {
        return false;
    }
    std::thread::sleep(Duration::from_micros(200));
    !readable()
}

/// A wake-up another thread of the process can ring (an `eventfd`), waited on by a
/// [`Waiter`] beside its listeners: a gateway's Zenoh callbacks hand over what arrived and
/// ring it. Ringing is one `write`, safe from any thread.
pub struct Doorbell {
    /// Owns the descriptor: it is closed when the bell is dropped.
    _fd: iceoryx2::prelude::FileDescriptor,
    raw: i32,
}

impl std::fmt::Debug for Doorbell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Doorbell({})", self.raw)
    }
}

impl Doorbell {
    pub fn new() -> Result<Doorbell, IpcError> {
        // SAFETY: eventfd has no memory-safety preconditions; the descriptor is owned below.
        let raw = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
        let fd =
            iceoryx2::prelude::FileDescriptor::new(raw).ok_or_else(|| port_err("doorbell", "eventfd", std::io::Error::last_os_error()))?;
        Ok(Doorbell { _fd: fd, raw })
    }

    pub fn ring(&self) {
        let one: u64 = 1;
        // SAFETY: writes 8 bytes from a valid u64 to a descriptor this value owns.
        unsafe {
            libc::write(self.raw, (&one as *const u64).cast(), 8);
        }
    }

    fn drain(&self) {
        let mut v: u64 = 0;
        // SAFETY: reads 8 bytes into a valid u64 from a non-blocking descriptor we own.
        unsafe {
            libc::read(self.raw, (&mut v as *mut u64).cast(), 8);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_killed_child_is_not_alive_before_it_is_reaped() {
        let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
        let pid = child.id();
        assert!(process_alive(pid), "a sleeping child is alive");
        child.kill().unwrap();
        // a zombie until reaped: signal 0 still reaches it
        let t = std::time::Instant::now();
        while std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| !s.contains(") Z")) && t.elapsed() < Duration::from_secs(5)
        {
            std::thread::sleep(Duration::from_millis(5));
        }
        // SAFETY: signal 0 to our own unreaped child.
        assert_eq!(unsafe { libc::kill(pid as i32, 0) }, 0, "the zombie still answers signal 0");
        assert!(!process_alive(pid), "a zombie is not alive");
        child.wait().unwrap();
        assert!(!process_alive(pid), "a reaped child is not alive");
    }

    #[test]
    fn a_watched_process_is_gone_once_killed_also_before_it_is_reaped() {
        let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
        let w = ProcessWatch::new(child.id());
        assert!(w.fd.is_some(), "pidfd_open is available on this kernel");
        assert!(w.alive(), "a sleeping child is alive");
        child.kill().unwrap();
        let t = std::time::Instant::now();
        while w.alive() && t.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(5));
        }
        // SAFETY: signal 0 to our own unreaped child.
        assert_eq!(unsafe { libc::kill(child.id() as i32, 0) }, 0, "not reaped yet: a zombie still answers signal 0");
        assert!(!w.alive(), "a killed child is gone to its watch before it is reaped");
        child.wait().unwrap();
        assert!(!w.alive(), "and after");
        // the fallback agrees
        let fallback = ProcessWatch { pid: child.id(), fd: None };
        assert!(!fallback.alive());
        assert!(ProcessWatch { pid: std::process::id(), fd: None }.alive());
    }

    #[test]
    fn a_policy_set_is_the_policy_in_force_and_proc_reads_it() {
        // a thread of its own: the policy is per thread, and the test harness shares threads
        std::thread::spawn(|| {
            set_sched(crate::Sched::Batch).expect("SCHED_BATCH needs no privilege");
            // SAFETY: querying the calling thread's policy.
            assert_eq!(unsafe { libc::sched_getscheduler(0) }, libc::SCHED_BATCH);
            // a child started now inherits it, and /proc shows it
            let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
            assert_eq!(sched_of(child.id()), Some(crate::Sched::Batch));
            let _ = child.kill();
            let _ = child.wait();
            set_sched(crate::Sched::Other).unwrap();
            assert_eq!(unsafe { libc::sched_getscheduler(0) }, libc::SCHED_OTHER);
        })
        .join()
        .unwrap();
        // real time is not inherited: a child of a real-time thread starts under the default
        if may_use(crate::Sched::Fifo) {
            std::thread::spawn(|| {
                set_sched(crate::Sched::Fifo).unwrap();
                assert_eq!(unsafe { libc::sched_getscheduler(0) } & !libc::SCHED_RESET_ON_FORK, libc::SCHED_FIFO);
                let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
                let policy = sched_of(child.id());
                let _ = child.kill();
                let _ = child.wait();
                set_sched(crate::Sched::Other).unwrap();
                assert_eq!(policy, Some(crate::Sched::Other));
            })
            .join()
            .unwrap();
        }
        assert_eq!(sched_of(u32::MAX), None);
        assert_eq!(crate::Sched::from_linux(2), None, "round-robin is none of ours");
    }
}
