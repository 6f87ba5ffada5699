//! The run folder's JSON files as types (MODEL-NOTES, "Run folder"; README, "Outputs"): the
//! recorder ([`crate::runtime`]) writes these and the readers ([`crate::analysis`]) read
//! them, so a key renamed on one side fails to compile on the other.
//!
//! **The bytes.** Each struct here that is a JSON object declares its fields in
//! alphabetical order, the order `serde_json::json!` maps give, so that the bytes do not
//! depend on the order of declaration (`tests::keys_are_sorted` checks it). The
//! event lines of `events.jsonl` are the exception: a model event starts with `step` and
//! `event`, then its fields in the order declared ([`EventLine`]); a fault event is sorted
//! ([`FaultLine`]).
//!
//! Fields that a minimal folder (MODEL-NOTES) or an older one lacks are `#[serde(default)]`,
//! so the readers still take them.

use serde::{Deserialize, Deserializer, Serialize};

/// The file written last, once everything else of the folder is (plots and `view.html`
/// included): a folder without it is incomplete. It holds no time or pid, so equivalent runs
/// get the same bytes.
pub const COMPLETE: &str = "complete.json";

/// The lock file a run holds on its `--out` folder while it writes it (removed at the end;
/// a run that was killed may leave it, without a lock).
pub const LOCK: &str = ".swarm-lock";

/// `complete.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Complete {
    pub complete: bool,
    /// The version of this folder format.
    pub format: u32,
}

impl Complete {
    pub const CURRENT: Complete = Complete { complete: true, format: 1 };
}

/// `Some(value)` for a key that is present, even as `null` (with `#[serde(default)]`:
/// `None` when absent).
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<Option<T>>, D::Error> {
    Option::<T>::deserialize(d).map(Some)
}

/// A target of `world.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Target {
    pub id: u32,
    pub x: i32,
    pub y: i32,
}

/// An obstacle area of `world.json` (cells `[x, x+w) x [y, y+h)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Area {
    pub h: i32,
    pub w: i32,
    pub x: i32,
    pub y: i32,
}

/// A navigation run's target region (cells `[x, x+w) x [y, y+h)`) and its centre cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Region {
    pub centre: [i32; 2],
    pub h: i32,
    pub w: i32,
    pub x: i32,
    pub y: i32,
}

/// A UAV's start in `world.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Start {
    #[serde(default)]
    pub heading: String,
    pub id: u32,
    pub x: i32,
    pub y: i32,
}

/// `world.json`: the map of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    #[serde(default)]
    pub free_cells: Option<u32>,
    pub height: i32,
    /// Navigation runs: the leader's id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leader: Option<u32>,
    /// Navigation runs: `vector` or `scalar`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leader_mode: Option<String>,
    #[serde(default)]
    pub obstacle_areas: Vec<Area>,
    pub obstacles: Vec<[i32; 2]>,
    #[serde(default)]
    pub period: Option<u32>,
    #[serde(default)]
    pub scenario: Option<String>,
    #[serde(default)]
    pub sd: Option<i32>,
    #[serde(default)]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_region: Option<Region>,
    pub targets: Vec<Target>,
    /// Start cells of the UAVs.
    #[serde(default)]
    pub uavs: Vec<Start>,
    pub width: i32,
}

/// `summary.json`'s `"lost"`: a planned failure (`--lose-uavs K --lose-at S`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Lost {
    pub after_step: u32,
    pub uavs: Vec<u32>,
}

/// `summary.json`'s `"revisit_response"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Responses {
    /// Every response, in the order of the revisits.
    pub all: Vec<u32>,
    #[serde(default)]
    pub max: Option<u32>,
    pub mean: Option<f64>,
    pub median: Option<f64>,
    #[serde(default)]
    pub min: Option<u32>,
}

/// `summary.json`: the run's headline figures; wall-clock and execution figures only under
/// [`Summary::runtime`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub coverage: f64,
    pub first_all_found_step: Option<u32>,
    /// The step each target was first found, by target id.
    #[serde(default)]
    pub first_found_step: Vec<Option<u32>>,
    #[serde(default)]
    pub free_cells: u32,
    /// Navigation runs: `vector` or `scalar`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leader: Option<String>,
    /// Navigation runs: `Some(None)` (written `null`) if the leader never arrived.
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub leader_arrival_step: Option<Option<u32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lost: Option<Lost>,
    /// Navigation runs: `navigate`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mission: Option<String>,
    #[serde(default)]
    pub obstacles_marked: u32,
    pub revisit_response: Responses,
    #[serde(default)]
    pub revisit_signals: u32,
    pub revisits: u32,
    /// Absent only in folders not written by a run (hand-made ones).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runtime: Option<Runtime>,
    pub scenario: String,
    pub seed: u64,
    pub steps: u32,
    pub strategy: String,
    pub targets: u32,
    pub targets_found: u32,
    pub uavs: u32,
}

impl Summary {
    /// One line for a terminal (`orchestrator summary`, the end of `run.sh`).
    pub fn one_line(&self) -> String {
        let (sps, mode, tiles) = self.runtime.as_ref().map_or((0.0, "?", "?"), |r| (r.steps_per_s(), r.mode(), r.tiles()));
        let processes = match &self.runtime {
            Some(Runtime::MultiProcess(m)) => m.processes.to_string(),
            _ => "?".into(),
        };
        format!(
            "  {sps:.1} steps/s ({mode}, tiles {tiles}, {processes} processes), targets found {}/{}, coverage {:.3}",
            self.targets_found, self.targets, self.coverage
        )
    }

    /// Navigation runs: the step the leader arrived, if it did.
    pub fn leader_arrival(&self) -> Option<u32> {
        self.leader_arrival_step.flatten()
    }
}

/// `summary.json`'s `"runtime"`: how the run went, the only part of the file that may differ
/// between equivalent runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
// one per summary: its size does not matter
#[allow(clippy::large_enum_variant)]
pub enum Runtime {
    MultiProcess(MultiRuntime),
    InProcess(InProcessRuntime),
}

impl Runtime {
    pub fn mode(&self) -> &str {
        match self {
            Runtime::MultiProcess(m) => &m.mode,
            Runtime::InProcess(i) => &i.mode,
        }
    }

    /// The tiling, `AxB`.
    pub fn tiles(&self) -> &str {
        match self {
            Runtime::MultiProcess(m) => &m.tiles,
            Runtime::InProcess(i) => &i.tiles,
        }
    }

    pub fn steps_per_s(&self) -> f64 {
        match self {
            Runtime::MultiProcess(m) => m.steps_per_s,
            Runtime::InProcess(i) => i.steps_per_s,
        }
    }
}

/// The `"runtime"` of an in-process run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InProcessRuntime {
    pub dropped_messages: u32,
    /// `in-process`.
    pub mode: String,
    pub steps_per_s: f64,
    /// The tiling, `AxB`.
    pub tiles: String,
    pub wall_clock_s: f64,
}

/// The `"runtime"` of a multi-process run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiRuntime {
    pub agent_context_switches_per_step: f64,
    pub agents: Vec<AgentStats>,
    pub chaos_kills: u32,
    /// Whether the place agents' state was copied (`--no-checkpoints` off).
    pub checkpoints: bool,
    /// iceoryx2 connections (sender-receiver pairs of ports) near the run's end
    /// (`msgs::ipc::census`).
    pub connections: u64,
    /// CPU time a step (user and system, microseconds) from the clock's start to near the
    /// run's end, of all the place agents, of all the UAVs, and of the orchestrator: of the
    /// agents alive at the end (the CPU of one that died and was replaced goes with it; its
    /// replacement's counts from its own start). Gateways are not counted.
    #[serde(default)]
    pub cpu_per_step_us: CpuPerStep,
    /// Kill to detection, per chaos kill (ms).
    pub detection_ms: Vec<f64>,
    pub dropped_messages: u32,
    /// Lost wake-ups the place agents' and the orchestrator's ticks made up for: stuck
    /// listeners, and ticks without a notification that found work (`msgs::ipc::WaitStats`).
    pub healed_wakeups: u64,
    /// The share of the machine's CPU time, from the clock's start to near the run's end,
    /// that the hypervisor gave to other guests while this one wanted it (`steal` in
    /// `/proc/stat`, 0 to 1; absent where it cannot be read). A run with a large share ran on
    /// a machine that was not all its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host_steal: Option<f64>,
    /// A run over several hosts: what crossed between them (absent on one host).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hosts: Option<HostsRuntime>,
    pub lost_uavs: Vec<u16>,
    pub messages_per_step: f64,
    /// `multi-process`.
    pub mode: String,
    pub orchestrator_wakeups_per_step: f64,
    pub place_wakeups_per_step: f64,
    /// iceoryx2 ports near the run's end.
    pub ports: u64,
    pub processes: u32,
    /// Death to resumed run, per restart (ms).
    pub recovery_ms: Vec<f64>,
    pub restarts: u32,
    /// The scheduling policy the run asked for (`--sched`).
    pub sched: String,
    /// iceoryx2 services near the run's end.
    pub services: u64,
    pub setup_s: Option<f64>,
    pub shm_bytes: u64,
    pub shm_files: u64,
    pub shm_mapped_bytes: u64,
    pub stale_reports: u64,
    pub steps_per_s: f64,
    /// The tiling, `AxB`.
    pub tiles: String,
    pub wall_clock_s: f64,
}

/// What crossed hosts in a run over several ([`MultiRuntime::hosts`]), from the gateways'
/// own counters as of their last report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HostsRuntime {
    /// Zenoh messages (a gateway sends one batch per peer and wake-up), per step.
    pub batches_per_step: f64,
    /// Bytes of those batches, per step.
    pub bytes_per_step: f64,
    /// Forwarded samples, requests, responses and wake-ups, per step.
    pub frames_per_step: f64,
    /// Mean time from a gateway sending a batch to its peer having delivered what it
    /// held (Zenoh and both gateways: what one hop adds), microseconds.
    pub hop_latency_us: f64,
    pub hosts: u16,
}

/// [`MultiRuntime::cpu_per_step_us`]: where a step's CPU goes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CpuPerStep {
    pub orchestrator: f64,
    pub place: f64,
    pub uav: f64,
}

/// One agent's figures in [`MultiRuntime::agents`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AgentStats {
    pub context_switches: Option<u64>,
    /// CPU time (user and system) it used from its start to near the run's end, in ms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_ms: Option<u64>,
    pub peak_rss_kib: Option<u64>,
    pub pid: u32,
    /// `place 1_0`, `uav 3`.
    pub role: String,
    /// The scheduling policy it ran under, as read from /proc near the run's end.
    pub sched: Option<String>,
}

/// A model line of `events.jsonl`: `{"step":S,"event":"NAME",...fields}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct EventLine {
    pub step: u32,
    #[serde(flatten)]
    pub event: ModelEvent,
}

/// A model event (MODEL-NOTES, "One step", 3): its fields in the order they are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum ModelEvent {
    ObstacleMarked { x: i32, y: i32, uav: u32 },
    TargetFound { target: u32, uav: u32 },
    TargetRevisited { target: u32, uav: u32, response: u32 },
    RevisitSignal { target: u32 },
    LeaderArrived { uav: u32 },
}

impl From<&msgs::Event> for ModelEvent {
    fn from(e: &msgs::Event) -> ModelEvent {
        match *e {
            msgs::Event::ObstacleMarked { uav, cell } => ModelEvent::ObstacleMarked { x: cell.x, y: cell.y, uav: uav.into() },
            msgs::Event::TargetFound { target, uav } => ModelEvent::TargetFound { target: target.into(), uav: uav.into() },
            msgs::Event::TargetRevisited { target, uav, response } => {
                ModelEvent::TargetRevisited { target: target.into(), uav: uav.into(), response }
            }
            msgs::Event::RevisitSignal { target } => ModelEvent::RevisitSignal { target: target.into() },
            msgs::Event::LeaderArrived { uav } => ModelEvent::LeaderArrived { uav: uav.into() },
        }
    }
}

/// A fault line of `events.jsonl` (keys sorted): an agent died, was restarted or is lost.
/// These lines differ between equivalent runs (pids, times) and are the only ones that may.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultLine {
    /// `uav K` or `place TX_TY`.
    pub agent: String,
    /// `agent_restarted` of a place agent: the epoch the run resumed in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epoch: Option<u32>,
    #[serde(flatten)]
    pub event: Fault,
}

impl FaultLine {
    pub fn step(&self) -> u32 {
        match self.event {
            Fault::AgentDied { step, .. } | Fault::AgentLost { step, .. } | Fault::AgentRestarted { step, .. } => step,
        }
    }

    /// The event's name, e.g. `agent_died`.
    pub fn name(&self) -> &'static str {
        match self.event {
            Fault::AgentDied { .. } => "agent_died",
            Fault::AgentLost { .. } => "agent_lost",
            Fault::AgentRestarted { .. } => "agent_restarted",
        }
    }
}

/// What happened to the agent of a [`FaultLine`] (keys sorted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Fault {
    AgentDied {
        pid: u32,
        status: String,
        step: u32,
    },
    /// A UAV that died with `--no-respawn`: the swarm carries on without it.
    AgentLost {
        pid: u32,
        status: String,
        step: u32,
    },
    AgentRestarted {
        pid: Option<u32>,
        recovery_ms: f64,
        resume_step: u32,
        step: u32,
    },
}

/// `agents.json` (multi-process only): the pid of every agent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Agents {
    pub agents: Vec<AgentEntry>,
    /// The orchestrator's pid.
    pub orchestrator: u32,
}

/// One agent of `agents.json`: a place agent has a `tile` (`TX,TY`), a UAV an `id`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AgentEntry {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u16>,
    pub kind: AgentKind,
    pub pid: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tile: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentKind {
    Place,
    Uav,
    /// A host's gateway (`id`: the host).
    Gateway,
}

/// A JSON file as the folder has it: pretty, with a final newline.
pub fn pretty<T: Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).expect("the schema types always serialise") + "\n"
}

/// Write `p` under a temporary name beside it, then rename it into place: a reader sees the
/// old file or the whole new one, never half of it. An error names the file.
pub fn write_atomically(p: &std::path::Path, s: &str) -> std::io::Result<()> {
    let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = p.with_file_name(format!(".{name}.tmp"));
    fn named<'a>(what: &'static str, q: &'a std::path::Path) -> impl FnOnce(std::io::Error) -> std::io::Error + 'a {
        move |e| std::io::Error::new(e.kind(), format!("{what} {}: {e}", q.display()))
    }
    std::fs::write(&tmp, s).map_err(named("writing", &tmp))?;
    std::fs::rename(&tmp, p).map_err(named("renaming into place", p))
}

/// Mark the run folder `dir` complete: `complete.json`, atomically. Call it after the last file.
pub fn mark_complete(dir: &std::path::Path) -> std::io::Result<()> {
    write_atomically(&dir.join(COMPLETE), &pretty(&Complete::CURRENT))
}

/// One line of `events.jsonl` (without its newline).
pub fn line<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).expect("the schema types always serialise")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What `json!` wrote before these types: the same value through a sorted map.
    fn sorted<T: Serialize>(v: &T) -> String {
        serde_json::to_string_pretty(&serde_json::to_value(v).unwrap()).unwrap() + "\n"
    }

    fn world() -> World {
        World {
            free_cells: Some(3),
            height: 2,
            leader: Some(0),
            leader_mode: Some("vector".into()),
            obstacle_areas: vec![Area { h: 1, w: 1, x: 0, y: 0 }],
            obstacles: vec![[0, 0]],
            period: Some(500),
            scenario: Some("a\"b".into()),
            sd: Some(4),
            seed: Some(1),
            target_region: Some(Region { centre: [1, 1], h: 1, w: 1, x: 1, y: 1 }),
            targets: vec![Target { id: 0, x: 1, y: 0 }],
            uavs: vec![Start { heading: "N".into(), id: 0, x: 1, y: 1 }],
            width: 2,
        }
    }

    fn multi() -> Runtime {
        Runtime::MultiProcess(MultiRuntime {
            agent_context_switches_per_step: 1.5,
            agents: vec![AgentStats {
                context_switches: None,
                cpu_ms: Some(12),
                peak_rss_kib: Some(3),
                pid: 7,
                role: "uav 0".into(),
                sched: Some("batch".into()),
            }],
            chaos_kills: 0,
            checkpoints: true,
            detection_ms: vec![1.25],
            dropped_messages: 0,
            healed_wakeups: 0,
            host_steal: Some(0.125),
            hosts: Some(HostsRuntime { batches_per_step: 1.0, bytes_per_step: 2.0, frames_per_step: 3.0, hop_latency_us: 4.0, hosts: 2 }),
            lost_uavs: vec![2],
            messages_per_step: 3.0,
            mode: "multi-process".into(),
            orchestrator_wakeups_per_step: 0.5,
            place_wakeups_per_step: 2.0,
            processes: 3,
            recovery_ms: vec![],
            restarts: 0,
            sched: "batch".into(),
            setup_s: None,
            services: 4,
            ports: 5,
            connections: 6,
            cpu_per_step_us: CpuPerStep { orchestrator: 1.5, place: 20.25, uav: 8.0 },
            shm_bytes: 1,
            shm_files: 2,
            shm_mapped_bytes: 3,
            stale_reports: 0,
            steps_per_s: 100.0,
            tiles: "2x2".into(),
            wall_clock_s: 0.1,
        })
    }

    fn summary(runtime: Runtime) -> Summary {
        Summary {
            coverage: 0.5,
            first_all_found_step: None,
            first_found_step: vec![Some(3), None],
            free_cells: 10,
            leader: Some("scalar".into()),
            leader_arrival_step: Some(None),
            lost: Some(Lost { after_step: 5, uavs: vec![7] }),
            mission: Some("navigate".into()),
            obstacles_marked: 1,
            revisit_response: Responses { all: vec![4, 2], max: Some(4), mean: Some(3.0), median: Some(3.0), min: Some(2) },
            revisit_signals: 2,
            revisits: 2,
            runtime: Some(runtime),
            scenario: "paper-50".into(),
            seed: 1,
            steps: 10,
            strategy: "pheromone".into(),
            targets: 2,
            targets_found: 1,
            uavs: 8,
        }
    }

    #[test]
    fn keys_are_sorted() {
        let inproc = Runtime::InProcess(InProcessRuntime {
            dropped_messages: 0,
            mode: "in-process".into(),
            steps_per_s: 1.0,
            tiles: "1x1".into(),
            wall_clock_s: 2.0,
        });
        assert_eq!(pretty(&world()), sorted(&world()));
        assert_eq!(pretty(&summary(multi())), sorted(&summary(multi())));
        assert_eq!(pretty(&summary(inproc.clone())), sorted(&summary(inproc)));
        let agents = Agents {
            agents: vec![
                AgentEntry { id: None, kind: AgentKind::Place, pid: 3, tile: Some("0,1".into()) },
                AgentEntry { id: Some(2), kind: AgentKind::Uav, pid: 4, tile: None },
            ],
            orchestrator: 1,
        };
        assert_eq!(pretty(&agents), sorted(&agents));
        for f in [
            FaultLine {
                agent: "place 0_1".into(),
                epoch: Some(2),
                event: Fault::AgentRestarted { pid: Some(5), recovery_ms: 1.5, resume_step: 4, step: 6 },
            },
            FaultLine {
                agent: "uav 1".into(),
                epoch: None,
                event: Fault::AgentRestarted { pid: None, recovery_ms: 1.0, resume_step: 4, step: 6 },
            },
            FaultLine { agent: "uav 1".into(), epoch: None, event: Fault::AgentDied { pid: 9, status: "signal: 9".into(), step: 6 } },
            FaultLine { agent: "uav 1".into(), epoch: None, event: Fault::AgentLost { pid: 9, status: "gone".into(), step: 6 } },
        ] {
            assert_eq!(line(&f), serde_json::to_value(&f).unwrap().to_string());
            assert_eq!(serde_json::from_str::<FaultLine>(&line(&f)).unwrap(), f);
        }
    }

    #[test]
    fn round_trips() {
        let s = summary(multi());
        assert_eq!(serde_json::from_str::<Summary>(&pretty(&s)).unwrap(), s);
        let inproc = summary(Runtime::InProcess(InProcessRuntime {
            dropped_messages: 0,
            mode: "in-process".into(),
            steps_per_s: 1.0,
            tiles: "1x1".into(),
            wall_clock_s: 2.0,
        }));
        assert_eq!(serde_json::from_str::<Summary>(&pretty(&inproc)).unwrap(), inproc);
        assert_eq!(serde_json::from_str::<World>(&pretty(&world())).unwrap(), world());
        let mut detect = summary(multi());
        detect.leader_arrival_step = None;
        assert_eq!(serde_json::from_str::<Summary>(&pretty(&detect)).unwrap().leader_arrival_step, None);
        assert_eq!(serde_json::from_str::<Summary>(&pretty(&s)).unwrap().leader_arrival_step, Some(None));
    }

    #[test]
    fn model_events_keep_their_written_order() {
        let cases = [
            (
                EventLine { step: 3, event: ModelEvent::ObstacleMarked { x: 4, y: -1, uav: 2 } },
                r#"{"step":3,"event":"obstacle_marked","x":4,"y":-1,"uav":2}"#,
            ),
            (
                EventLine { step: 3, event: ModelEvent::TargetFound { target: 1, uav: 0 } },
                r#"{"step":3,"event":"target_found","target":1,"uav":0}"#,
            ),
            (
                EventLine { step: 9, event: ModelEvent::TargetRevisited { target: 1, uav: 3, response: 7 } },
                r#"{"step":9,"event":"target_revisited","target":1,"uav":3,"response":7}"#,
            ),
            (EventLine { step: 9, event: ModelEvent::RevisitSignal { target: 4 } }, r#"{"step":9,"event":"revisit_signal","target":4}"#),
            (EventLine { step: 20, event: ModelEvent::LeaderArrived { uav: 0 } }, r#"{"step":20,"event":"leader_arrived","uav":0}"#),
        ];
        for (e, text) in cases {
            assert_eq!(line(&e), text);
            assert_eq!(serde_json::from_str::<EventLine>(text).unwrap(), e);
        }
    }
}
