//! The figures of a multi-process run, counted as it goes, and made into `summary.json`'s
//! `"runtime"` at its end.

use crate::schema;
use msgs::StepReport;
use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

/// What the supervisor counts during the run.
#[derive(Default)]
pub struct Tally {
    pub dropped: u32,
    /// The tiles' own counters, as of the last merged step.
    pub agent_dropped: u32,
    pub messages: u64,
    pub place_wakeups: u64,
    pub healed: u64,
    pub stale: u64,
    pub chaos_kills: u32,
    /// When the last chaos kill was sent, and how long each death took to be noticed.
    pub killed_at: Option<Instant>,
    pub detections: Vec<f64>,
    pub recoveries: Vec<f64>,
    /// Each gateway's latest figures.
    pub gateways: BTreeMap<u16, msgs::GatewayStats>,
}

/// What is measured at the run's end, beside the tally.
pub struct End<'a> {
    pub steps: u32,
    pub tiles: usize,
    /// The tiling, `AxB`.
    pub tiling: String,
    pub processes: u32,
    pub agents: Vec<schema::AgentStats>,
    /// The agents' context switches, all together.
    pub switches: u64,
    /// CPU seconds since the clock started: the orchestrator's, all the place agents', all the
    /// UAVs'.
    pub cpu: (f64, f64, f64),
    /// The share of the machine's CPU time the hypervisor took from the clock's start on.
    pub steal: Option<f64>,
    /// The orchestrator's own wake-ups; the lost ones its and the UAVs' ticks made up for
    /// (the UAVs' from the heal board of host 0's namespace).
    pub wakeups: u64,
    pub healed: u64,
    pub lost: &'a BTreeSet<u16>,
    /// The hosts of a run over several.
    pub hosts: Option<u16>,
    pub checkpoints: bool,
    pub sched: String,
    pub setup_s: Option<f64>,
    pub wall_clock_s: f64,
    /// iceoryx2's services, ports and connections near the end.
    pub census: (u64, u64, u64),
    /// The run's files in `/dev/shm`: how many, their memory, their mapped size.
    pub shm: (usize, u64, u64),
}

impl Tally {
    /// A step is merged: the tiles' counters (cumulative) as of that step.
    pub fn on_step(&mut self, v: &[StepReport]) {
        self.agent_dropped = v.iter().map(|r| r.dropped).sum();
        self.messages = v.iter().map(|r| r.messages).sum();
        self.place_wakeups = v.iter().map(|r| r.wakeups).sum();
        self.healed = v.iter().map(|r| r.healed as u64).sum();
    }

    /// Messages dropped anywhere: by the orchestrator, the place agents and the gateways.
    pub fn dropped_messages(&self) -> u32 {
        self.dropped + self.agent_dropped + self.gateways.values().map(|g| g.dropped as u32).sum::<u32>()
    }

    pub fn runtime(&self, end: End) -> schema::MultiRuntime {
        let per_step = |x: f64| x / end.steps.max(1) as f64;
        let g = self.gateways.values();
        let sum = |f: fn(&msgs::GatewayStats) -> u64| g.clone().map(f).sum::<u64>() as f64;
        schema::MultiRuntime {
            agent_context_switches_per_step: per_step(end.switches as f64),
            agents: end.agents,
            chaos_kills: self.chaos_kills,
            checkpoints: end.checkpoints,
            detection_ms: self.detections.clone(),
            dropped_messages: self.dropped_messages(),
            healed_wakeups: self.healed + end.healed,
            host_steal: end.steal,
            hosts: end.hosts.map(|hosts| schema::HostsRuntime {
                batches_per_step: per_step(sum(|s| s.batches_out)),
                bytes_per_step: per_step(sum(|s| s.bytes_out)),
                frames_per_step: per_step(sum(|s| s.frames_out)),
                hop_latency_us: sum(|s| s.hop_us_sum) / sum(|s| s.batches_in).max(1.0),
                hosts,
            }),
            lost_uavs: end.lost.iter().copied().collect(),
            messages_per_step: per_step(self.messages as f64),
            mode: "multi-process".into(),
            orchestrator_wakeups_per_step: per_step(end.wakeups as f64),
            place_wakeups_per_step: per_step(self.place_wakeups as f64) / end.tiles as f64,
            processes: end.processes,
            recovery_ms: self.recoveries.clone(),
            restarts: self.recoveries.len() as u32,
            sched: end.sched,
            setup_s: end.setup_s,
            services: end.census.0,
            ports: end.census.1,
            connections: end.census.2,
            cpu_per_step_us: schema::CpuPerStep {
                orchestrator: per_step(end.cpu.0 * 1e6),
                place: per_step(end.cpu.1 * 1e6),
                uav: per_step(end.cpu.2 * 1e6),
            },
            shm_bytes: end.shm.1,
            shm_files: end.shm.0 as u64,
            shm_mapped_bytes: end.shm.2,
            stale_reports: self.stale,
            steps_per_s: end.steps as f64 / end.wall_clock_s.max(1e-9),
            tiles: end.tiling,
            wall_clock_s: end.wall_clock_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::supervisor::clock::tests::report;
    use msgs::TileId;

    #[test]
    fn the_tally_sums_every_tiles_counters_and_every_drop() {
        let mut t = Tally { dropped: 2, ..Default::default() };
        let mut v = vec![report(TileId::new(0, 0), 1), report(TileId::new(1, 0), 1)];
        v[0].dropped = 3;
        v[1].dropped = 4;
        v[0].wakeups = 10;
        v[1].wakeups = 30;
        t.on_step(&v);
        t.gateways.insert(1, msgs::GatewayStats { host: 1, dropped: 5, ..Default::default() });
        assert_eq!(t.dropped_messages(), 2 + 3 + 4 + 5);
        t.recoveries = vec![12.0, 30.0];
        let lost = BTreeSet::from([7]);
        let end = End {
            steps: 10,
            tiles: 2,
            tiling: "2x1".into(),
            processes: 11,
            agents: Vec::new(),
            switches: 50,
            cpu: (0.5, 2.0, 1.0),
            steal: Some(0.25),
            wakeups: 20,
            healed: 1,
            lost: &lost,
            hosts: None,
            checkpoints: true,
            sched: "batch".into(),
            setup_s: Some(0.5),
            wall_clock_s: 2.0,
            census: (1, 2, 3),
            shm: (4, 5, 6),
        };
        let rt = t.runtime(end);
        assert_eq!((rt.restarts, rt.steps_per_s, rt.place_wakeups_per_step), (2, 5.0, 2.0));
        assert_eq!((rt.agent_context_switches_per_step, rt.lost_uavs.as_slice()), (5.0, &[7][..]));
        assert!(rt.hosts.is_none());
        assert_eq!(rt.host_steal, Some(0.25));
        // 10 steps: the CPU seconds a step, in microseconds, by kind of process
        assert_eq!(rt.cpu_per_step_us, schema::CpuPerStep { orchestrator: 50_000.0, place: 200_000.0, uav: 100_000.0 });
    }
}
