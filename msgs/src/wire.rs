//! Every message that crosses a process boundary, and the plain data the pure models
//! exchange in-process (the same types, so the two runs cannot drift apart).

use crate::grid::{Cell, Heading, TileId, Tiling};
use crate::scenario::Scenario;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// How a UAV chose its move at a step (the `mode` column of `trajectories.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Mode {
    Start,
    Info,
    Random,
    Target,
    Escape,
    Stay,
    /// The exhaustive-search baseline following its fixed route.
    Sweep,
    /// Navigation: the leader on the pheromone field (Algorithm 2).
    Leader,
    /// Navigation: a follower flocking after the leader (Algorithm 3).
    Follower,
    /// After the leader's arrival: a UAV outside the target region heading into it.
    Transit,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Start => "start",
            Mode::Info => "info",
            Mode::Random => "random",
            Mode::Target => "target",
            Mode::Escape => "escape",
            Mode::Stay => "stay",
            Mode::Sweep => "sweep",
            Mode::Leader => "leader",
            Mode::Follower => "follower",
            Mode::Transit => "transit",
        }
    }
}

/// A navigating UAV's continuous state (Section 5): position and velocity in cells (cell
/// `(x, y)` is the unit square centred on the point `(x, y)`), and, for the leader, whether
/// it has reached the centre of the target region at this step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Nav {
    pub pos: DVec2,
    pub vel: DVec2,
    pub arrived: bool,
}

/// A UAV's state between steps: its cell and heading, plus the route index of the
/// exhaustive baseline (0 for the pheromone strategy), and its continuous state while it
/// navigates (`None` once it detects).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavState {
    pub uav: u16,
    pub cell: Cell,
    pub heading: Heading,
    pub route: u32,
    pub nav: Option<Nav>,
}

impl UavState {
    /// Whether this is the navigation's leader (UAV 0) still leading: its window is the
    /// leader's (radius [`Scenario::leader_window`], with the guiding field).
    pub fn leading(&self) -> bool {
        self.uav == 0 && self.nav.is_some_and(|n| !n.arrived)
    }
}

/// Every UAV's state at step 0, from the scenario: navigating UAVs start at rest on the
/// point of their cell.
pub fn start_states_of(s: &Scenario) -> Vec<UavState> {
    s.uavs
        .iter()
        .enumerate()
        .map(|(k, u)| {
            let cell = Cell::new(u.x, u.y);
            let nav = s.navigates().then(|| Nav { pos: DVec2::new(u.x as f64, u.y as f64), vel: DVec2::ZERO, arrived: false });
            UavState { uav: k as u16, cell, heading: u.heading, route: 0, nav }
        })
        .collect()
}

/// The cell that contains the continuous position `p` (round half up).
pub fn cell_of(p: DVec2) -> Cell {
    Cell::new((p.x + 0.5).floor() as i32, (p.y + 0.5).floor() as i32)
}

/// One UAV's move at step `step`: from `p(t-1)` to `p(t)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Move {
    pub step: u32,
    pub uav: u16,
    pub from: Cell,
    pub to: Cell,
    pub heading: Heading,
    pub mode: Mode,
    /// The route index after the move (exhaustive baseline), carried so a restarted UAV
    /// can resume.
    pub route: u32,
    /// The continuous state after the move, while navigating.
    pub nav: Option<Nav>,
}

impl Move {
    /// The UAV's state after this move.
    pub fn state_after(&self) -> UavState {
        UavState { uav: self.uav, cell: self.to, heading: self.heading, route: self.route, nav: self.nav }
    }
}

/// A follower within the communication radius of the one asking (Eq. 17): its state at
/// `S(t-1)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peer {
    pub uav: u16,
    pub pos: DVec2,
    pub vel: DVec2,
}

/// The leader's broadcast after step `step` (its own radio, Section 5): its state then,
/// `None` once it has stopped leading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Beacon {
    pub step: u32,
    pub nav: Option<Nav>,
}

/// A target the UAV senses and wants (never found, or its revisit signal is on).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SensedTarget {
    pub id: u16,
    pub cell: Cell,
}

/// Everything a UAV needs to decide step `step`: the state `S(t-1)` within radius SD of
/// its cell, served by the place agent that owns that cell. The cells are the in-map
/// offsets of [`crate::window_offsets`] in that order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    pub step: u32,
    pub uav: u16,
    pub center: Cell,
    #[serde(with = "dense::f64s")]
    pub tau: Vec<f64>,
    #[serde(with = "dense::f64s")]
    pub eps: Vec<f64>,
    #[serde(with = "dense::f64s")]
    pub sigma: Vec<f64>,
    #[serde(with = "dense::bools")]
    pub obstacle: Vec<bool>,
    pub targets: Vec<SensedTarget>,
    /// The guiding field of the target region (navigation; empty otherwise).
    #[serde(with = "dense::f64s")]
    pub nav: Vec<f64>,
    /// A follower's neighbours within `comm_r`, by UAV id (navigation; empty otherwise).
    pub peers: Vec<Peer>,
}

/// A window with no cells (a buffer to fill: [`crate::layout::WindowRef::copy_into`]).
pub fn empty_window() -> Window {
    Window {
        step: 0,
        uav: 0,
        center: Cell::new(0, 0),
        tau: Vec::new(),
        eps: Vec::new(),
        sigma: Vec::new(),
        obstacle: Vec::new(),
        targets: Vec::new(),
        nav: Vec::new(),
        peers: Vec::new(),
    }
}

/// A target's record as a place agent keeps it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TargetRecord {
    pub id: u16,
    pub cell: Cell,
    /// First visit step, if found.
    pub found: Option<u32>,
    pub last_visit: u32,
    /// The step at which the revisit signal turned on, while it is on.
    pub signal: Option<u32>,
}

impl TargetRecord {
    pub fn new(id: u16, cell: Cell) -> Self {
        Self { id, cell, found: None, last_visit: 0, signal: None }
    }

    /// Wanted: never found, or its revisit signal is on.
    pub fn wanted(&self) -> bool {
        self.found.is_none() || self.signal.is_some()
    }
}

/// What happened at a step. Sorted by [`Event::order_key`] they give the canonical order of
/// `events.jsonl` whatever the tiling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Event {
    ObstacleMarked {
        uav: u16,
        cell: Cell,
    },
    TargetFound {
        target: u16,
        uav: u16,
    },
    TargetRevisited {
        target: u16,
        uav: u16,
        response: u32,
    },
    RevisitSignal {
        target: u16,
    },
    /// The leader reached the centre of the target region.
    LeaderArrived {
        uav: u16,
    },
}

impl Event {
    /// (phase, uav, kind, y, x, target): marks and visits in UAV id order (a UAV's obstacle
    /// marks in row-major cell order, then its visit), then revisit signals by target id.
    pub fn order_key(&self) -> (u8, u16, u8, i32, i32, u16) {
        match *self {
            Event::ObstacleMarked { uav, cell } => (0, uav, 0, cell.y, cell.x, 0),
            Event::TargetFound { target, uav } | Event::TargetRevisited { target, uav, .. } => (0, uav, 1, 0, 0, target),
            Event::LeaderArrived { uav } => (0, uav, 2, 0, 0, 0),
            Event::RevisitSignal { target } => (1, 0, 0, 0, 0, target),
        }
    }
}

/// One cell's fields, in a dump.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellFields {
    pub tau: f64,
    pub eps: f64,
    pub sigma: f64,
    /// The guiding field (0 unless navigating).
    pub nav: f64,
}

/// A place agent's account of one step, sent to the orchestrator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    pub step: u32,
    pub tile: TileId,
    /// Moves reported to this tile at this step (by the owner of `from`).
    pub moves: Vec<Move>,
    pub events: Vec<Event>,
    /// Covered free cells of this tile after the step.
    pub covered_free: u32,
    /// Targets of this tile found at least once.
    pub found: u32,
    /// The tile's cells in row-major order, at the steps asked for.
    pub fields: Option<Vec<CellFields>>,
    /// Messages this agent has dropped since it started (cumulative).
    pub dropped: u32,
    /// Messages this agent has sent or received since it started (cumulative).
    pub messages: u64,
    /// Times this agent's process woke up since it started (cumulative; 0 in-process).
    pub wakeups: u64,
    /// Lost wake-ups its ticks healed since it started (cumulative; see `ipc::WaitStats`).
    pub healed: u32,
    /// The tile's state after this step, for a restart (when the run keeps copies).
    pub checkpoint: Option<TileCheckpoint>,
}

/// One rectangle of a tile's cells that a neighbour needs: `S(t)` over the part of the
/// sender's tile within the halo radius of the receiver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Strip {
    pub to: TileId,
    pub rect: crate::grid::Rect,
    #[serde(with = "dense::f64s")]
    pub tau: Vec<f64>,
    #[serde(with = "dense::f64s")]
    pub eps: Vec<f64>,
    #[serde(with = "dense::f64s")]
    pub sigma: Vec<f64>,
    #[serde(with = "dense::bools")]
    pub known: Vec<bool>,
    pub targets: Vec<TargetRecord>,
    /// The guiding field (navigation; empty otherwise).
    #[serde(with = "dense::f64s")]
    pub nav: Vec<f64>,
}

/// The exchange a place agent takes part in, as its neighbours wait for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Exchange {
    /// After a roll-back to `step`: the strips of `S(step)`, which refill the halos (a
    /// tile's snapshot holds its own cells only).
    Halo,
    /// Step `step`: the moves reported to the sender at that step, with its strips of
    /// `S(step - 1)`. One per tile and step.
    Step,
}

/// What a UAV sends to a place agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum UavRequest {
    /// The move of a step, sent to the place agent that served that step's window.
    Report(Move),
    /// Ask for the window of `step` at `state.cell` (sent to the owner of that cell).
    Query { step: u32, state: UavState },
    /// `Report(m)` and then `Query { step: m.step + 1, state: m.state_after() }` in one
    /// request, answered with that window: for a UAV whose new cell lies in the tile that
    /// served its window (most steps), one request instead of two.
    Advance(Move),
}

/// A step-scoped message of one *epoch*: the epoch grows whenever the run rolls back to a
/// checkpoint after a place agent died, so that what was sent before the roll-back is
/// recognised and dropped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stamped<T> {
    pub epoch: u32,
    pub body: T,
}

/// A place agent's state as of the end of step `step` (its own cells only; the halo comes
/// back from the neighbours): the copy the orchestrator keeps to restart it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TileCheckpoint {
    pub step: u32,
    pub tile: TileId,
    #[serde(with = "dense::f64s")]
    pub tau: Vec<f64>,
    #[serde(with = "dense::f64s")]
    pub eps: Vec<f64>,
    #[serde(with = "dense::f64s")]
    pub sigma: Vec<f64>,
    #[serde(with = "dense::bools")]
    pub known: Vec<bool>,
    #[serde(with = "dense::bools")]
    pub covered: Vec<bool>,
    pub targets: Vec<TargetRecord>,
    /// The guiding field (navigation; empty otherwise).
    #[serde(with = "dense::f64s")]
    pub nav: Vec<f64>,
    /// The navigating followers near the tile, for the windows of `step + 1`.
    pub peers: Vec<Peer>,
    /// The UAVs whose query for `step + 1` this tile expects.
    pub expected: Vec<UavState>,
}

/// Who says hello to the orchestrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Role {
    Place(TileId),
    Uav(u16),
    /// The gateway of host `h` of a run over several hosts (crate `gateway`).
    Gateway(u16),
}

/// An agent's first words: it asks for the run's configuration (`ready: false`), then,
/// once every port it needs is open, says it is ready (`ready: true`). The clock starts
/// when every agent is ready, so no message is sent before its receivers exist.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    pub role: Role,
    pub pid: u32,
    pub ready: bool,
    /// The run's secret (`SWARM_RUN_TOKEN`, handed out by whoever started the agent): a
    /// process started by hand with the right `--run` but not by the launcher is no agent of
    /// the run, and the orchestrator ignores it.
    pub token: u64,
}

/// The run's configuration, handed to every agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    pub scenario: Scenario,
    pub tiling: Tiling,
    pub steps: u32,
    pub dump_steps: Vec<u32>,
    /// How many steps place agents may run ahead of the last step the orchestrator recorded.
    pub lookahead: u32,
    /// Where a UAV resumes (its state before `resume_step`), when it is (re)started.
    pub resume: Option<(u32, UavState)>,
    /// The orchestrator's process id: agents exit when it is gone.
    pub orchestrator_pid: u32,
    /// The current epoch (see [`Stamped`]).
    pub epoch: u32,
    /// A replacement place agent's state to start from.
    pub tile_resume: Option<TileCheckpoint>,
    /// Whether place agents send a [`TileCheckpoint`] with the step reports of every
    /// [`RunConfig::checkpoint_every`]-th step.
    pub checkpoints: bool,
    /// A planned failure (`--lose-uavs`): these UAVs die right after reporting step
    /// `lose_at` and are not replaced.
    pub lose_at: u32,
    pub lose_uavs: Vec<u16>,
    /// How many hosts the run spans (`--hosts`; 1: one iceoryx2 namespace, no gateway).
    /// Where each agent lives follows from it ([`crate::hosts::Plan`]).
    pub hosts: u16,
    /// The Linux scheduling policy of every process of the run (`--sched`).
    pub sched: Sched,
}

/// How Linux schedules the processes of a multi-process run (`orchestrator run --sched`).
/// The model does not depend on it: any policy gives the same run folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Sched {
    /// `SCHED_OTHER`: the kernel's default.
    Other,
    /// `SCHED_BATCH` (the default): a woken process does not preempt a running one, so a
    /// place agent that wakes its UAVs finishes its step before they run.
    #[default]
    Batch,
    /// `SCHED_FIFO` at priority 1: real-time, each process runs until it waits. Needs
    /// `CAP_SYS_NICE` or an `RLIMIT_RTPRIO` of at least 1 (`ulimit -r`).
    Fifo,
}

impl Sched {
    pub fn name(self) -> &'static str {
        match self {
            Sched::Other => "other",
            Sched::Batch => "batch",
            Sched::Fifo => "fifo",
        }
    }

    /// The policy of Linux's number for it (`/proc/PID/stat` field 41); `None` for the
    /// others (round-robin, idle, deadline).
    pub fn from_linux(policy: u32) -> Option<Sched> {
        match policy {
            0 => Some(Sched::Other),
            1 => Some(Sched::Fifo),
            3 => Some(Sched::Batch),
            _ => None,
        }
    }
}

impl RunConfig {
    /// Where every agent of the run lives.
    pub fn plan(&self) -> crate::hosts::Plan {
        crate::hosts::Plan::new(self.hosts, &self.scenario, &self.tiling)
    }

    /// Place agents keep a snapshot of, and send the orchestrator a checkpoint of, every step
    /// that is a multiple of this (half the lookahead): a roll-back goes to the last such step
    /// that was recorded. Every step would cost each tile a copy and an encoding of its cells
    /// per step, and the orchestrator their decoding: at 165 processes that was a tenth of
    /// the machine.
    pub fn checkpoint_every(&self) -> u32 {
        (self.lookahead / 2).max(1)
    }

    /// How many recent states an agent keeps so that any roll-back finds its step: the
    /// lookahead it may be ahead of the last recorded step, one checkpoint interval back from
    /// that, and a margin.
    pub fn history_len(&self) -> usize {
        (self.lookahead + self.checkpoint_every()) as usize + 4
    }
}

/// The orchestrator's word to the agents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Control {
    /// Place agents may run up to and including this step.
    RunUntil(u32),
    /// The run is over (or aborted): exit.
    Shutdown,
    /// UAV `0` died and is being restarted: the place agent that knows where it is says so.
    Locate(u16),
    /// UAV `0` died and is not replaced (`--no-respawn`): the swarm carries on without it.
    Lost(u16),
    /// A place agent died and was replaced: every agent returns to its state at the end of
    /// `step` and carries on in `epoch`.
    Rollback { epoch: u32, step: u32 },
}

/// What a place agent sends the orchestrator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ToOrchestrator {
    /// A gateway's counters since it started (sent every supervision tick).
    Gateway(GatewayStats),
    Step {
        epoch: u32,
        report: Box<StepReport>,
    },
    /// Where a UAV resumes: it must next ask for the window of `step` in `state`.
    Located {
        uav: u16,
        step: u32,
        state: UavState,
    },
}

/// What a gateway sends another in one Zenoh message: all it drained in one wake-up, in
/// order (data before the events that announce it). The bytes inside are the local
/// messages as they were sent, `postcard(version, run, body)`: a gateway never decodes the
/// model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GatewayBatch<'a> {
    /// The sending host, and its gateway's process id: a restarted gateway is a new
    /// incarnation, whose peers drop what they held for the old one.
    pub from: u16,
    pub pid: u32,
    /// The sender's `CLOCK_MONOTONIC` when it sent the batch, in nanoseconds (the hosts of a
    /// run share one machine's clock, so the receiver can measure the hop).
    pub sent_ns: u64,
    #[serde(borrow)]
    pub frames: Vec<Frame<'a>>,
}

/// One forwarded thing. `origin` names the sending port at the sending gateway (a
/// publisher of reports, a UAV's client), so that the receiving gateway keeps one proxy port
/// per origin and no proxy carries more than one sender's traffic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Frame<'a> {
    /// A sample of a topic, to be published on the receiver's host.
    Publish {
        route: crate::hosts::TopicRoute,
        origin: u32,
        #[serde(borrow, serialize_with = "raw::bytes")]
        bytes: &'a [u8],
    },
    /// A request to the service's owner; `seq` is the sender's, for the response.
    Request {
        route: crate::hosts::EndpointRoute,
        origin: u32,
        seq: u64,
        #[serde(borrow, serialize_with = "raw::bytes")]
        bytes: &'a [u8],
    },
    /// The response to request `seq` of the receiver.
    Response {
        seq: u64,
        #[serde(borrow, serialize_with = "raw::bytes")]
        bytes: &'a [u8],
    },
    /// The server let request `seq` go without a response (a UAV's report): the receiver
    /// lets its request go too.
    Done { seq: u64 },
    /// Wake the receivers of this event on the receiver's host.
    Notify(crate::hosts::EventRoute),
}

/// A gateway's counters since it started: what it sent to other hosts and how long the
/// batches it received took to arrive and be delivered.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GatewayStats {
    pub host: u16,
    pub batches_out: u64,
    pub frames_out: u64,
    pub bytes_out: u64,
    pub batches_in: u64,
    /// Sum over received batches of (delivered locally - sent by the peer), microseconds.
    pub hop_us_sum: u64,
    /// Batches that did not decode, and samples or requests it could not pass on.
    pub dropped: u64,
}

/// Borrowed byte strings written with `serialize_bytes`: postcard's bytes are the same as
/// for a sequence of `u8` (a varint length, then the bytes), but copied at once instead of
/// one call per byte (which was most of the cost of sending a neighbour exchange).
/// Deserializing `&[u8]` takes the bytes path already.
mod raw {
    use serde::Serializer;

    pub fn bytes<S: Serializer>(b: &&[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(b)
    }
}

/// Dense arrays of a tile's fields, written as one byte string each (postcard: a varint
/// byte length, then the bytes) instead of one serializer call per element: a `Vec<f64>` as
/// the 8 little-endian bytes of every value, a `Vec<bool>` as one byte 0 or 1 per value.
/// Strips, windows and checkpoints are mostly such arrays; element by element, decoding
/// them was the largest single cost of receiving a neighbour exchange at 8x8 tiles.
/// A byte string of the wrong length, or a flag other than 0 or 1, fails to decode.
pub mod dense {
    use serde::de::{Error, Visitor};
    use serde::{Deserializer, Serializer};
    use std::fmt;

    pub mod f64s {
        use super::*;

        pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
            #[cfg(target_endian = "little")]
            {
                // SAFETY: f64 has no padding and no invalid bit patterns as bytes; the byte
                // view covers exactly the slice's memory and lives no longer than `v`.
                let bytes = unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) };
                s.serialize_bytes(bytes)
            }
            #[cfg(not(target_endian = "little"))]
            {
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                s.serialize_bytes(&bytes)
            }
        }

        struct V;

        impl Visitor<'_> for V {
            type Value = Vec<f64>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a byte string of little-endian f64 values")
            }

            fn visit_bytes<E: Error>(self, b: &[u8]) -> Result<Vec<f64>, E> {
                if !b.len().is_multiple_of(8) {
                    return Err(E::invalid_length(b.len(), &"a multiple of 8 bytes"));
                }
                Ok(b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
            }
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            d.deserialize_bytes(V)
        }
    }

    /// Little-endian `f64` values, borrowed from a message ([`crate::layout`]).
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    pub struct F64s<'a>(&'a [u8]);

    impl<'a> F64s<'a> {
        /// The values in `b`, 8 bytes each (a trailing part of a value is never read).
        pub fn new(b: &'a [u8]) -> F64s<'a> {
            F64s(&b[..b.len() / 8 * 8])
        }
    }

    impl F64s<'_> {
        pub fn len(&self) -> usize {
            self.0.len() / 8
        }
        pub fn is_empty(&self) -> bool {
            self.0.is_empty()
        }
        /// Value `k` (panics past the end, as a slice does).
        pub fn get(&self, k: usize) -> f64 {
            f64::from_le_bytes(self.0[8 * k..8 * k + 8].try_into().expect("8 bytes"))
        }
        pub fn iter(&self) -> impl Iterator<Item = f64> + '_ {
            self.0.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        }
        /// Values `from..from + dst.len()` into `dst` (panics past the end, as a slice does):
        /// one copy of the bytes on a little-endian machine.
        pub fn copy_to(&self, from: usize, dst: &mut [f64]) {
            let src = &self.0[8 * from..8 * (from + dst.len())];
            #[cfg(target_endian = "little")]
            // SAFETY: `src` is exactly `dst`'s size in bytes; every bit pattern is an f64; the
            // ranges do not overlap (`dst` is borrowed mutably).
            unsafe {
                std::ptr::copy_nonoverlapping(src.as_ptr(), dst.as_mut_ptr().cast::<u8>(), src.len())
            };
            #[cfg(not(target_endian = "little"))]
            for (d, c) in dst.iter_mut().zip(src.chunks_exact(8)) {
                *d = f64::from_le_bytes(c.try_into().expect("8 bytes"));
            }
        }
        /// All the values into `dst`, reused: no allocation once it has the room.
        pub fn read_into(&self, dst: &mut Vec<f64>) {
            // written once: no zeroing of the room first
            dst.clear();
            dst.extend(self.iter());
        }
    }

    /// Flags 0 or 1, borrowed from a message ([`crate::layout`]).
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    pub struct Flags<'a>(&'a [u8]);

    impl<'a> Flags<'a> {
        /// The flags in `b`, if every byte is 0 or 1.
        pub fn new(b: &'a [u8]) -> Option<Flags<'a>> {
            // eight at a time: a byte is 0 or 1 when none of its bits 1-7 is set
            let mut words = b.chunks_exact(8);
            let ok = words.all(|w| u64::from_ne_bytes(w.try_into().expect("8 bytes")) & 0xfefe_fefe_fefe_fefe == 0)
                && words.remainder().iter().all(|&x| x <= 1);
            ok.then_some(Flags(b))
        }
    }

    impl Flags<'_> {
        pub fn len(&self) -> usize {
            self.0.len()
        }
        pub fn is_empty(&self) -> bool {
            self.0.is_empty()
        }
        pub fn get(&self, k: usize) -> bool {
            self.0[k] == 1
        }
        pub fn iter(&self) -> impl Iterator<Item = bool> + '_ {
            self.0.iter().map(|&x| x == 1)
        }
        /// Flags `from..from + dst.len()` into `dst` (panics past the end, as a slice does).
        pub fn copy_to(&self, from: usize, dst: &mut [bool]) {
            let src = &self.0[from..from + dst.len()];
            for (d, &x) in dst.iter_mut().zip(src) {
                *d = x == 1;
            }
        }
        /// All the flags into `dst`, reused: no allocation once it has the room.
        pub fn read_into(&self, dst: &mut Vec<bool>) {
            dst.clear();
            dst.extend(self.iter());
        }
    }

    pub mod bools {
        use super::*;

        pub fn serialize<S: Serializer>(v: &[bool], s: S) -> Result<S::Ok, S::Error> {
            // SAFETY: a bool is one byte, 0 or 1, so every bool slice is a valid u8 slice of
            // the same length; the view lives no longer than `v`.
            let bytes = unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), v.len()) };
            s.serialize_bytes(bytes)
        }

        struct V;

        impl Visitor<'_> for V {
            type Value = Vec<bool>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a byte string of flags 0 or 1")
            }

            fn visit_bytes<E: Error>(self, b: &[u8]) -> Result<Vec<bool>, E> {
                b.iter()
                    .map(|&x| match x {
                        0 => Ok(false),
                        1 => Ok(true),
                        _ => Err(E::invalid_value(serde::de::Unexpected::Unsigned(x.into()), &"a flag 0 or 1")),
                    })
                    .collect()
            }
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<bool>, D::Error> {
            d.deserialize_bytes(V)
        }
    }
}
