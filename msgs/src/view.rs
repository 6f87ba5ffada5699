//! What the orchestrator publishes for watchers (`orchestrator watch`): one [`ViewFrame`] per
//! merged step and one on every supervision tick (agent health), and now and then the whole
//! map's fields ([`ViewFields`]). Read-only for watchers; a watcher that is slow or gone only
//! loses frames (see `ipc::Bus::view_publisher`). Encoded like every message, with
//! [`crate::encode`] (protocol version and run id first).

use crate::wire::{Event, Move, Role};
use serde::{Deserialize, Serialize};

/// Every frame names its run folder and orchestrator, so a watcher that joins at any moment
/// can read the map (`world.json`) and notice the end of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewFrame {
    /// The run folder, absolute.
    pub run_dir: String,
    pub orchestrator_pid: u32,
    /// The steps the run will take.
    pub steps: u32,
    pub body: ViewBody,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ViewBody {
    /// A merged step, as recorded.
    Step(ViewStep),
    /// The agents' health between steps (published on the orchestrator's 100 ms tick).
    Health(Health),
}

/// A merged step: its moves (by UAV id), events (canonical order), targets found and coverage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewStep {
    pub step: u32,
    pub moves: Vec<Move>,
    pub events: Vec<Event>,
    pub found: u32,
    /// Covered free cells / free cells, as `metrics.csv` has it.
    pub coverage: f64,
    pub health: Health,
}

/// How an agent is, as the orchestrator sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AgentState {
    Alive,
    /// Died; a replacement is on its way.
    Restarting,
    /// Died and is not replaced (`--no-respawn`, `--lose-uavs`).
    Lost,
}

impl AgentState {
    pub fn name(self) -> &'static str {
        match self {
            AgentState::Alive => "alive",
            AgentState::Restarting => "restarting",
            AgentState::Lost => "lost",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AgentHealth {
    pub role: Role,
    pub state: AgentState,
    /// Replacements started for this role so far.
    pub restarts: u32,
    /// Its process now (0 before its hello).
    pub pid: u32,
    /// The host it lives on (0 on a run over one host).
    pub host: u16,
    /// A place agent's wake-ups and messages per second over the last second or so (0 for
    /// the others, which do not report them).
    pub wakeups_per_s: f32,
    pub messages_per_s: f32,
    /// Its resident memory (KiB) as `/proc/PID/statm` had it lately (0: not read).
    pub rss_kib: u32,
}

/// Every agent's state, and the run's pace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Health {
    /// The last recorded step.
    pub step: u32,
    /// Recorded steps per second over the last second or so (wall clock).
    pub steps_per_s: f64,
    pub agents: Vec<AgentHealth>,
}

/// The whole map's pheromones after `step`, row-major (`y` outer), as `f32`: assembled from
/// the tiles' restart checkpoints (or the dumped fields at a `--dump-fields` step). `nav` is
/// empty unless the run navigates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewFields {
    pub step: u32,
    pub width: u32,
    pub height: u32,
    pub target: Vec<f32>,
    pub obstacle: Vec<f32>,
    pub path: Vec<f32>,
    pub nav: Vec<f32>,
}

/// The largest encoded [`ViewFrame`] of a run: `uavs` moves, `events` events, `agents`
/// agents, a run folder path of `dir_len` bytes (computed with the real encoder).
pub fn frame_bound(uavs: usize, events: usize, agents: usize, dir_len: usize) -> usize {
    use crate::grid::{Cell, Heading, TileId};
    use crate::wire::{Mode, Nav};
    let far = Cell { x: i32::MIN, y: i32::MIN };
    let nav = Nav { pos: glam::DVec2::MAX, vel: glam::DVec2::MAX, arrived: true };
    let mv = Move {
        step: u32::MAX,
        uav: u16::MAX,
        from: far,
        to: far,
        heading: Heading::SE,
        mode: Mode::Transit,
        route: u32::MAX,
        nav: Some(nav),
    };
    let health = Health {
        step: u32::MAX,
        steps_per_s: f64::MAX,
        agents: vec![
            AgentHealth {
                role: Role::Place(TileId::new(u16::MAX, u16::MAX)),
                state: AgentState::Restarting,
                restarts: u32::MAX,
                pid: u32::MAX,
                host: u16::MAX,
                wakeups_per_s: f32::MAX,
                messages_per_s: f32::MAX,
                rss_kib: u32::MAX,
            };
            agents
        ],
    };
    let ev = Event::TargetRevisited { target: u16::MAX, uav: u16::MAX, response: u32::MAX };
    let ob = Event::ObstacleMarked { uav: u16::MAX, cell: far };
    let step =
        ViewStep { step: u32::MAX, moves: vec![mv; uavs], events: vec![ev.max_by_len(ob); events], found: u32::MAX, coverage: 1.0, health };
    crate::encode(
        u64::MAX,
        &ViewFrame { run_dir: "x".repeat(dir_len), orchestrator_pid: u32::MAX, steps: u32::MAX, body: ViewBody::Step(step) },
    )
    .len()
}

/// The largest encoded [`ViewFields`] of a `width x height` map.
pub fn fields_bound(width: usize, height: usize, nav: bool) -> usize {
    let n = width * height;
    let f = ViewFields {
        step: u32::MAX,
        width: u32::MAX,
        height: u32::MAX,
        target: vec![0.0; n],
        obstacle: vec![0.0; n],
        path: vec![0.0; n],
        nav: if nav { vec![0.0; n] } else { vec![] },
    };
    crate::encode(u64::MAX, &f).len()
}

trait LongerOf {
    fn max_by_len(self, other: Self) -> Self;
}

impl LongerOf for Event {
    fn max_by_len(self, other: Event) -> Event {
        if crate::encode(0, &self).len() >= crate::encode(0, &other).len() {
            self
        } else {
            other
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{decode, encode, Cell, Heading, Mode, TileId};

    fn frame() -> ViewFrame {
        let mv = Move {
            step: 3,
            uav: 1,
            from: Cell::new(1, 2),
            to: Cell::new(2, 2),
            heading: Heading::E,
            mode: Mode::Info,
            route: 0,
            nav: None,
        };
        ViewFrame {
            run_dir: "/tmp/r".into(),
            orchestrator_pid: 42,
            steps: 100,
            body: ViewBody::Step(ViewStep {
                step: 3,
                moves: vec![mv],
                events: vec![Event::ObstacleMarked { uav: 1, cell: Cell::new(-3, 9) }, Event::RevisitSignal { target: 2 }],
                found: 1,
                coverage: 0.25,
                health: Health {
                    step: 3,
                    steps_per_s: 812.5,
                    agents: vec![AgentHealth {
                        role: Role::Place(TileId::new(1, 0)),
                        state: AgentState::Restarting,
                        restarts: 2,
                        pid: 77,
                        host: 1,
                        wakeups_per_s: 900.5,
                        messages_per_s: 3100.0,
                        rss_kib: 14_000,
                    }],
                },
            }),
        }
    }

    #[test]
    fn frames_round_trip_and_fit_their_bound() {
        let f = frame();
        let b = encode(7, &f);
        assert_eq!(decode::<ViewFrame>(7, &b).unwrap(), f);
        assert!(b.len() <= frame_bound(1, 2, 1, f.run_dir.len()));
        assert!(matches!(decode::<ViewFrame>(8, &b), Err(crate::WireError::OtherRun { .. })));
        let fields =
            ViewFields { step: 1, width: 2, height: 1, target: vec![1.0, 2.0], obstacle: vec![0.0; 2], path: vec![2.0; 2], nav: vec![] };
        let b = encode(7, &fields);
        assert_eq!(decode::<ViewFields>(7, &b).unwrap(), fields);
        assert!(b.len() <= fields_bound(2, 1, false));
    }

    #[test]
    fn garbage_never_panics() {
        for n in 0..64u8 {
            let bytes: Vec<u8> = (0..n).map(|i| i.wrapping_mul(37).wrapping_add(n)).collect();
            let _ = decode::<ViewFrame>(7, &bytes);
            let _ = decode::<ViewFields>(7, &bytes);
        }
    }
}
