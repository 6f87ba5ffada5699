//! Where every service of a run is opened, with its limits: the run's services sized by
//! the run ([`RunBus`]), and the config and view services, which need no size ([`Bus`]).

use super::{Bus, Client, Listener, Notifier, Publisher, RunBus, Server, Subscriber, Svc, SPARE};
use crate::hosts::Plan;
use crate::ipc::{port_err, IpcError, Kind};
use crate::service::{self, Endpoint, Topic};
use iceoryx2::prelude::*;
use serde::Serialize;
use std::marker::PhantomData;
use std::time::{Duration, Instant};

type ReqResFactory = iceoryx2::service::port_factory::request_response::PortFactory<Svc, [u8], (), [u8], ()>;
type PubSubFactory = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, [u8], ()>;
type EventFactory = iceoryx2::service::port_factory::event::PortFactory<Svc>;

impl Bus {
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
        let (clients, active) = if name == service::config_name() { (l.config_clients(), 2) } else { (l.uavs + SPARE, 2) };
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
