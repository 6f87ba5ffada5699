//! The run's namespace and a process's membership of it: [`Bus`], and [`RunBus`] once the
//! run's size is known ([`Limits`]). Where each service is opened is in `open`, the typed
//! ports over postcard bytes in `typed`.

mod open;
mod typed;

pub use open::{EVENT_ID_MAX, VIEW_BUFFER, VIEW_WATCHERS};
pub use typed::{connect, drain_events, notify, Client, Incoming, Publisher, Reply, Request, Server, Subscriber};

use super::{port_err, IpcError};
use crate::hosts::Plan;
use crate::service;
use iceoryx2::prelude::*;

pub type Svc = ipc::Service;
pub type Notifier = iceoryx2::port::notifier::Notifier<Svc>;
/// Which publisher sent a sample (a gateway keeps one proxy per origin).
pub type PublisherId = iceoryx2::identifiers::UniquePublisherId;
/// Which client sent a request.
pub type ClientId = iceoryx2::identifiers::UniqueClientId;
pub type Listener = iceoryx2::port::listener::Listener<Svc>;

/// Port limits of a run; every process computes the same from the run's size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    pub tiles: usize,
    pub uavs: usize,
    pub lookahead: usize,
    /// The hosts of the run: each other host's gateway asks for the configuration on its own
    /// behalf and on its agents' (through host 0's gateway, [`PROXY_SPARE`]).
    pub hosts: usize,
}

impl Limits {
    pub fn for_run(tiles: usize, uavs: usize, lookahead: u32) -> Limits {
        Limits { tiles, uavs, lookahead: lookahead as usize, hosts: 1 }
    }
    /// The same limits for a run over `hosts` hosts.
    pub fn with_hosts(self, hosts: u16) -> Limits {
        Limits { hosts: usize::from(hosts.max(1)), ..self }
    }
    /// Clients of the config service: every agent, and per host its gateway with the
    /// [`PROXY_SPARE`] proxies of replaced agents that the gateway of host 0 may still hold.
    pub fn config_clients(&self) -> usize {
        self.agents() + self.hosts * (1 + PROXY_SPARE)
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

/// Ports beyond one per process that a service allows (see `Limits::agents`); a tile's
/// server allows `uavs + SPARE` clients.
pub const SPARE: usize = 8;

/// Proxy ports a gateway keeps per peer and service beyond the agents that could use them
/// (those of agents that were replaced, closed least recently used first).
pub const PROXY_SPARE: usize = 4;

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
/// (`iox2_<run>_`) and this user's folder of runs ([`super::user_dir`]) as its root; host
/// `h > 0` has `iox2_<run>_.h<h>_` (no run name holds a '.', so no run's prefix is another
/// host's) and `<user_dir>h<h>/`. Processes of
/// two hosts never open one file.
pub fn namespace(run_name: &str, host: u16) -> (String, String) {
    let base = service::iox_prefix(run_name);
    match host {
        0 => (base, super::user_dir().to_string()),
        h => (format!("{base}.h{h}_"), format!("{}h{h}/", super::user_dir())),
    }
}

/// [`run_config`] for host `host` of the run ([`namespace`]).
pub fn run_config_on(run_name: &str, host: u16) -> Result<Config, IpcError> {
    let mut cfg = Config::default();
    // this user's folder, 0700, before iceoryx2 makes anything in it (a host's own root
    // inside it iceoryx2 makes itself)
    super::ensure_user_dir()?;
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
        let limits = Limits::for_run(cfg.tiling.nx() * cfg.tiling.ny(), cfg.scenario.n_uavs(), cfg.lookahead).with_hosts(cfg.hosts);
        let plan = cfg.plan();
        RunBus { bus: self, limits, plan: plan.is_multi_host().then_some(plan) }
    }

    fn name(name: &str) -> Result<ServiceName, IpcError> {
        ServiceName::new(name).map_err(|e| port_err("service name", name, e))
    }
}
