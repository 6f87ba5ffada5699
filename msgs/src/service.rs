//! The services of a run, built in one place. A data service is a typed value: a [`Topic`]
//! (publish-subscribe) or an [`Endpoint`] (request-response) pairs its name, what it is for
//! ([`Kind`], which fixes its pattern and limits), its message types and the largest message
//! a sender may send ([`crate::bounds`]), so that no call site pairs them by hand; the
//! typed ports of `ipc` take nothing else. Events carry no data: they are names. Every run
//! has its own iceoryx2 prefix (see [`iox_prefix`]), so the names need not carry the run.

use crate::grid::{TileId, Tiling};
use crate::hosts::{EndpointRoute, EventRoute, TopicRoute};
use crate::layout::{ExchangeMsg, WindowMsg};
use crate::view::{ViewFields, ViewFrame};
use crate::{bounds, Beacon, Control, Hello, RunConfig, Scenario, Stamped, ToOrchestrator, UavRequest};
use std::marker::PhantomData;

/// What a publish-subscribe service is for; fixes its limits (see `ipc::Bus`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Orchestrator -> all agents, history 1.
    Control,
    /// Place agents -> orchestrator.
    Reports,
    /// Place agent -> its neighbours (moves and strips, [`crate::layout`]).
    Neighbours,
    /// The leader -> every follower: the newest samples win, and late joiners get the
    /// recent history.
    Beacon,
    /// A place agent -> the tiles two away that are not its neighbours (those see its
    /// exchange in their own port): how far it has published
    /// ([`crate::progress`]). Only the newest value matters: safe overflow, history 1, and
    /// a reader that stops reading never blocks the writer. (An iceoryx2 blackboard would
    /// be a cheaper read, but 0.10 does not remove a dead process's blackboard writer, and a
    /// blackboard has one writer: the replacement of a killed place agent could not write.)
    Progress,
    /// The orchestrator -> watchers: fixed limits (a watcher may come before the run's size
    /// is known), lossy by design.
    View,
}

/// A publish-subscribe service carrying `T`; senders size their samples by `max_len`.
#[derive(Debug, Clone)]
pub struct Topic<T> {
    name: String,
    kind: Kind,
    max_len: usize,
    /// How gateways name it (`None`: the view topics, which never leave host 0).
    route: Option<TopicRoute>,
    _t: PhantomData<fn() -> T>,
}

/// The message type of a service a gateway forwards: bytes it never decodes.
#[derive(Debug, Clone, Copy)]
pub enum Raw {}

impl<T> Topic<T> {
    fn new(name: String, kind: Kind, max_len: usize) -> Topic<T> {
        Topic { name, kind, max_len, route: None, _t: PhantomData }
    }
    fn routed(mut self, r: TopicRoute) -> Topic<T> {
        self.route = Some(r);
        self
    }
    pub fn route(&self) -> Option<TopicRoute> {
        self.route
    }
    /// This topic as bytes (for a gateway).
    pub fn erase(self) -> Topic<Raw> {
        Topic { name: self.name, kind: self.kind, max_len: self.max_len, route: self.route, _t: PhantomData }
    }
    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn kind(&self) -> Kind {
        self.kind
    }
    /// The largest encoded message a publisher of this topic sends.
    pub fn max_len(&self) -> usize {
        self.max_len
    }
}

/// A request-response service: requests `Req` of at most `request_len` bytes answered by
/// `Resp` of at most `response_len` bytes.
#[derive(Debug, Clone)]
pub struct Endpoint<Req, Resp> {
    name: String,
    request_len: usize,
    response_len: usize,
    _t: PhantomData<fn(Req) -> Resp>,
}

impl<Req, Resp> Endpoint<Req, Resp> {
    /// This endpoint as bytes (for a gateway).
    pub fn erase(self) -> Endpoint<Raw, Raw> {
        Endpoint { name: self.name, request_len: self.request_len, response_len: self.response_len, _t: PhantomData }
    }
    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn request_len(&self) -> usize {
        self.request_len
    }
    pub fn response_len(&self) -> usize {
        self.response_len
    }
}

/// The iceoryx2 file-name prefix of a run: `iox2_<run>_`. Only `[A-Za-z0-9_-]` survive.
pub fn iox_prefix(run: &str) -> String {
    let clean: String = run.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    format!("iox2_{clean}_")
}

/// Check a run name (the iceoryx2 namespace): 1 to 64 of `[A-Za-z0-9_-]`, so that it is a
/// valid file-name prefix as it stands and two names never map to one prefix.
pub fn check_run_name(name: &str) -> Result<String, String> {
    let ok = !name.is_empty() && name.len() <= 64 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(name.to_string())
    } else {
        Err(format!("`{name}`: a run name is 1 to 64 letters, digits, '_' or '-'"))
    }
}

/// Request-response: agents ask the orchestrator for the run configuration. Its
/// responses are sized by the orchestrator ([`config_answering`]); an agent only asks.
pub fn config() -> Endpoint<Hello, RunConfig> {
    Endpoint { name: CONFIG.into(), request_len: bounds::hello(), response_len: 0, _t: PhantomData }
}

/// [`config`] as the orchestrator serves it: answers up to a run configuration `cfg` with
/// any resume point or a tile checkpoint of up to `checkpoint_len` bytes.
pub fn config_answering(cfg: &RunConfig, checkpoint_len: usize) -> Endpoint<Hello, RunConfig> {
    Endpoint { response_len: bounds::run_config(cfg, checkpoint_len), ..config() }
}

const CONFIG: &str = "swarm/config";

/// [`config_answering`] for the run `cfg` describes: what the orchestrator serves, and what
/// a gateway serves on the orchestrator's behalf on another host.
pub fn config_served(cfg: &RunConfig) -> Endpoint<Hello, RunConfig> {
    let cp_len = cfg.tiling.tiles().map(|t| bounds::step_report(&cfg.scenario, &cfg.tiling, t)).max().unwrap_or(0);
    config_answering(cfg, cp_len)
}

/// The name of [`config`] (the config service is opened before the run's size is known).
pub fn config_name() -> &'static str {
    CONFIG
}

/// Publish-subscribe: the orchestrator's [`Control`] (history 1).
pub fn control() -> Topic<Control> {
    Topic::new("swarm/control".into(), Kind::Control, bounds::control()).routed(TopicRoute::Control)
}

/// Publish-subscribe: every place agent's [`crate::StepReport`] (and `Located` answers) to the
/// orchestrator, sized for the largest tile of `tiling`.
pub fn reports(s: &Scenario, tiling: &Tiling) -> Topic<ToOrchestrator> {
    let max = tiling.tiles().map(|t| bounds::step_report(s, tiling, t)).max().unwrap_or(0);
    Topic::new("swarm/reports".into(), Kind::Reports, max).routed(TopicRoute::Reports)
}

/// Event: wakes the orchestrator.
pub fn orchestrator_event() -> String {
    "swarm/orchestrator".into()
}

/// Request-response: UAVs to the place agent of tile `t` ([`UavRequest`] -> a
/// [`crate::Window`] in the fixed layout of [`crate::layout`]).
pub fn tile_requests(s: &Scenario, t: TileId) -> Endpoint<Stamped<UavRequest>, WindowMsg> {
    Endpoint {
        name: format!("swarm/tile/{t}/requests"),
        request_len: bounds::uav_request(),
        response_len: bounds::window_for(s),
        _t: PhantomData,
    }
}

/// Publish-subscribe: tile `t`'s neighbour exchange (moves and strips, in the fixed layout
/// of [`crate::layout`]) to its neighbours.
pub fn tile_neighbours(s: &Scenario, tiling: &Tiling, t: TileId) -> Topic<ExchangeMsg> {
    Topic::new(format!("swarm/tile/{t}/neighbours"), Kind::Neighbours, bounds::neighbours(s, tiling, t)).routed(TopicRoute::Neighbours(t))
}

/// The shared-memory segment (in `/dev/shm`) where the tiles of the namespace with
/// `prefix` keep their progress (`board::ProgressBoard`); it carries the prefix, so it goes
/// with the run's other files.
pub fn progress_board(prefix: &str) -> String {
    format!("{prefix}progress.board")
}

/// The control board of a namespace (`msgs::board::ControlGate`), in `/dev/shm`.
pub fn control_board(prefix: &str) -> String {
    format!("{prefix}control.board")
}

/// The heal board of a namespace (`msgs::board::ProgressBoard::open_heals`), in `/dev/shm`.
pub fn heal_board(prefix: &str) -> String {
    format!("{prefix}heals.board")
}

/// Publish-subscribe: how far the place agent of tile `t` has published ([`crate::progress`]),
/// for the tiles two away on other hosts (on its own host, the board: `progress_board`).
pub fn tile_progress(t: TileId) -> Topic<u64> {
    Topic::new(format!("swarm/tile/{t}/progress"), Kind::Progress, bounds::progress()).routed(TopicRoute::Progress(t))
}

/// Event: wakes the place agent of tile `t`.
pub fn tile_event(t: TileId) -> String {
    format!("swarm/tile/{t}")
}

/// Event: wakes UAV `k`.
pub fn uav_event(k: u16) -> String {
    format!("swarm/uav/{k}")
}

/// Publish-subscribe: the leader's [`Beacon`] to every follower (its own radio; history kept
/// for followers that join late).
pub fn leader_beacon() -> Topic<Stamped<Beacon>> {
    Topic::new("swarm/leader".into(), Kind::Beacon, bounds::beacon()).routed(TopicRoute::Beacon)
}

/// Event: wakes the followers when the leader has published.
pub fn leader_event() -> String {
    "swarm/leader/event".into()
}

/// Publish-subscribe: the orchestrator's [`ViewFrame`] per merged step and per supervision
/// tick, for watchers (`orchestrator watch`); lossy by design. `max_len` bounds a frame of
/// the run ([`crate::view::frame_bound`]); a watcher, which does not know the run's size,
/// subscribes by [`view_frames_any`].
pub fn view_frames(max_len: usize) -> Topic<ViewFrame> {
    Topic::new("swarm/view".into(), Kind::View, max_len)
}

/// [`view_frames`] for a subscriber (no bound: subscribers send nothing).
pub fn view_frames_any() -> Topic<ViewFrame> {
    view_frames(0)
}

/// Publish-subscribe: the whole map's fields ([`ViewFields`]) for watchers, now and then.
pub fn view_fields(width: usize, height: usize, nav: bool) -> Topic<ViewFields> {
    Topic::new("swarm/view/fields".into(), Kind::View, crate::view::fields_bound(width, height, nav))
}

/// [`view_fields`] for a subscriber.
pub fn view_fields_any() -> Topic<ViewFields> {
    Topic::new("swarm/view/fields".into(), Kind::View, 0)
}

/// Event: wakes the watchers after a view frame.
pub fn view_event() -> String {
    "swarm/view/event".into()
}

/// Event: wakes the gateway of this host (a run over several hosts): every publisher of a
/// topic with subscribers on another host notifies it after each send.
pub fn gateway_event() -> String {
    "swarm/gateway".into()
}

/// The topic a gateway forwards as `r`.
pub fn topic_for(r: TopicRoute, s: &Scenario, tiling: &Tiling) -> Topic<Raw> {
    match r {
        TopicRoute::Control => control().erase(),
        TopicRoute::Reports => reports(s, tiling).erase(),
        TopicRoute::Neighbours(t) => tile_neighbours(s, tiling, t).erase(),
        TopicRoute::Progress(t) => tile_progress(t).erase(),
        TopicRoute::Beacon => leader_beacon().erase(),
    }
}

/// The endpoint a gateway forwards as `r`, with the limits its owner serves it with.
pub fn endpoint_for(r: EndpointRoute, cfg: &RunConfig) -> Endpoint<Raw, Raw> {
    match r {
        EndpointRoute::Config => config_served(cfg).erase(),
        EndpointRoute::Tile(t) => tile_requests(&cfg.scenario, t).erase(),
    }
}

/// The event a gateway forwards as `r`.
pub fn event_for(r: EventRoute) -> String {
    match r {
        EventRoute::Tile(t) => tile_event(t),
        EventRoute::Uav(k) => uav_event(k),
        EventRoute::Orchestrator => orchestrator_event(),
        EventRoute::Leader => leader_event(),
    }
}
