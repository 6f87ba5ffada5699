//! What a run is asked to do, checked before anything is written: the one clap definition
//! of every run option ([`RawRunOptions`]), and the checked options every part of a run
//! takes ([`RunOptions`], with its [`MultiOptions`] and [`RunNamespace`]).

use msgs::scenario::LeaderMode;
use msgs::{Scenario, Strategy, Tiling};
use std::path::PathBuf;

/// Bad input from the user: exit code 2, nothing written.
#[derive(Debug, thiserror::Error)]
pub enum UsageError {
    #[error(transparent)]
    Scenario(#[from] msgs::ScenarioError),
    #[error("--run-name `{name}`: {len} characters, but this user's iceoryx2 paths allow at most {max} on a run over {hosts} host(s) (an event listener's socket path must fit in 108 bytes)")]
    RunNameTooLong { name: String, len: usize, max: usize, hosts: u16 },
    #[error(transparent)]
    Tiling(#[from] msgs::grid::TilingError),
    #[error("--dump-fields: `{0}` is not a step number")]
    DumpSyntax(String),
    #[error("--dump-fields: step {step} is outside 1..={steps}")]
    DumpRange { step: u32, steps: u32 },
    #[error("--field-frames `{0}`: expected auto, off or a number of steps (at least 1)")]
    FieldFrames(String),
    #[error("--steps {0}: must be at least 1")]
    Steps(u32),
    #[error("--strategy `{0}`: expected pheromone or exhaustive")]
    Strategy(String),
    #[error("--lookahead {0}: must lie in 1..=64")]
    Lookahead(u32),
    #[error("--stall-timeout-s {0}: must be at least 1")]
    StallTimeout(u32),
    #[error("--leader {0}: scenario `{1}` does not navigate (its mission is detect)")]
    LeaderWithoutNavigation(String, String),
    #[error("--lose-uavs {k}: must lie in 1..{n} (the scenario has {n} UAVs and one must remain)")]
    LoseUavs { k: u32, n: usize },
    #[error("--lose-at {at}: must lie in 1..={steps} (and --lose-uavs must be given)")]
    LoseAt { at: u32, steps: u32 },
    #[error(transparent)]
    Memory(#[from] crate::runtime::budget::MemoryError),
    #[error(transparent)]
    Hosts(#[from] msgs::hosts::HostsError),
    #[error("--hosts {0}: a run over several hosts is multi-process, and its orchestrator starts every agent (not --in-process, not --external-agents)")]
    HostsMode(u16),
    #[error("--router-addr `{0}`: not an IP address")]
    RouterAddr(String),
    #[error("--host-netns `{0}`: a namespace prefix is 1 to 32 letters, digits, '_' or '-'")]
    HostNetns(String),
}

/// `--strategy`: how the UAVs search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyArg {
    /// The paper's digital pheromones.
    Pheromone,
    /// The boustrophedon baseline.
    Exhaustive,
}

impl StrategyArg {
    /// Parse a name (`pheromone`, `exhaustive`), e.g. of `orchestrator sweep --strategy`.
    pub fn parse(s: &str) -> Result<StrategyArg, UsageError> {
        <StrategyArg as clap::ValueEnum>::from_str(s, false).map_err(|_| UsageError::Strategy(s.to_string()))
    }
}

impl From<StrategyArg> for Strategy {
    fn from(s: StrategyArg) -> Strategy {
        match s {
            StrategyArg::Pheromone => Strategy::Pheromone,
            StrategyArg::Exhaustive => Strategy::Exhaustive,
        }
    }
}

/// `--leader`: how a navigation leader reads the pheromones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LeaderArg {
    /// As vectors (Eqs. 12-15).
    Vector,
    /// As scalars (the paper's comparison).
    Scalar,
}

impl From<LeaderArg> for LeaderMode {
    fn from(l: LeaderArg) -> LeaderMode {
        match l {
            LeaderArg::Vector => LeaderMode::Vector,
            LeaderArg::Scalar => LeaderMode::Scalar,
        }
    }
}

/// `--sched`: how Linux schedules the processes of a multi-process run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SchedArg {
    /// SCHED_OTHER, the kernel's default.
    Other,
    /// SCHED_BATCH: a woken process does not preempt a running one.
    Batch,
    /// SCHED_FIFO, priority 1 (real-time; needs CAP_SYS_NICE or `ulimit -r` >= 1).
    Fifo,
}

/// `other`, `batch` or `fifo`, as `--sched` spells it.
pub fn sched_name(s: SchedArg) -> &'static str {
    msgs::Sched::from(s).name()
}

impl From<SchedArg> for msgs::Sched {
    fn from(s: SchedArg) -> msgs::Sched {
        match s {
            SchedArg::Other => msgs::Sched::Other,
            SchedArg::Batch => msgs::Sched::Batch,
            SchedArg::Fifo => msgs::Sched::Fifo,
        }
    }
}

/// How many steps place agents may run ahead of the recorder by default. It also sets how
/// often they send checkpoints (every half lookahead), each a copy and an encoding of the
/// whole tile and the orchestrator's decoding of it: 16 costs 5-10 % less CPU than 8 on
/// paper-100 over 4x4 tiles (re-measure: `orchestrator run --scenario paper-100 --tiles 4x4
/// --steps 2000 --lookahead 8` against `--lookahead 16`, alternating; docs/PERFORMANCE.md).
pub const DEFAULT_LOOKAHEAD: u32 = 16;

/// A checked run request.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub scenario: Scenario,
    pub steps: u32,
    pub out: PathBuf,
    pub dump_steps: Vec<u32>,
    /// The steps of the page's field frames (`field-frames.bin`, [`crate::frames`]).
    pub frame_steps: Vec<u32>,
    pub tiling: Tiling,
    pub tiles_spec: (i32, i32),
    pub in_process: bool,
    pub force: bool,
    pub lookahead: u32,
    /// The run's name (the run id in every message) and its iceoryx2 namespace.
    pub namespace: RunNamespace,
    /// Where the agent binaries are (multi-process).
    pub bin_dir: Option<PathBuf>,
    pub progress: bool,
    /// What only the multi-process run uses (supervision, restarts, fault injection).
    pub multi: MultiOptions,
    /// A planned failure: the UAVs `lose_uavs` are lost after step `lose_at` (0: none).
    pub lose_at: u32,
    pub lose_uavs: Vec<u16>,
}

impl RunOptions {
    /// Every step whose whole fields the place agents report: the dumps and the frames.
    pub fn field_steps(&self) -> Vec<u32> {
        let mut v: Vec<u32> = self.dump_steps.iter().chain(&self.frame_steps).copied().collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// Options only the multi-process run has.
#[derive(Debug, Clone)]
pub struct MultiOptions {
    /// Start the agents here (false: a launch script starts them).
    pub spawn: bool,
    /// How long the start-up may go without any agent saying hello or ready (a live agent
    /// that is merely slow keeps it going; a dead one is noticed by its pid).
    pub handshake_timeout: std::time::Duration,
    /// How long a step may make no progress before the run is aborted.
    pub stall_timeout: std::time::Duration,
    /// Restart a UAV that dies (at its last cell and heading; the run stays identical);
    /// otherwise the swarm carries on without it and the run records when it was lost.
    pub respawn_uavs: bool,
    /// Keep a copy of every place agent's state and restart one that dies (the run rolls
    /// back to the last recorded step and stays identical).
    pub restart_places: bool,
    /// Fault injection: SIGKILL one agent (place or UAV, chosen by `chaos_seed`) every
    /// `chaos_every` recorded steps (0 = never).
    pub chaos_every: u32,
    pub chaos_seed: u64,
    /// The scheduling policy of every process of the run (`--sched`).
    pub sched: msgs::Sched,
    /// Where the agents live (`--hosts`).
    pub hosts: HostOptions,
}

/// `--hosts`, `--host-netns`, `--router-addr`, `--router-port`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostOptions {
    pub hosts: u16,
    /// Host h's processes start in network namespace `<netns><h>`.
    pub netns: Option<String>,
    pub router_addr: std::net::IpAddr,
    pub router_port: u16,
}

impl Default for HostOptions {
    fn default() -> Self {
        HostOptions { hosts: 1, netns: None, router_addr: std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST), router_port: 0 }
    }
}

impl Default for MultiOptions {
    fn default() -> Self {
        MultiOptions {
            spawn: true,
            handshake_timeout: std::time::Duration::from_secs(20),
            stall_timeout: std::time::Duration::from_secs(30),
            respawn_uavs: true,
            restart_places: true,
            chaos_every: 0,
            chaos_seed: 1,
            sched: msgs::Sched::default(),
            hosts: HostOptions::default(),
        }
    }
}

/// The iceoryx2 namespace of a run: its name, made into each host's prefix and root path by
/// `msgs::ipc`, for as many hosts as the run has. Computed once, when the options are
/// checked; every file, lock and node of the run is found through it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunNamespace {
    name: String,
    hosts: u16,
}

impl RunNamespace {
    /// The namespace of run `name` over `hosts` hosts (checked: at least 1).
    pub fn new(name: String, hosts: u16) -> RunNamespace {
        RunNamespace { name, hosts: hosts.max(1) }
    }

    /// The run's name: `--run` of its agents, the run id in every message.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The iceoryx2 configuration of every host of the run (one that cannot be made is left
    /// out: its host has nothing to clean).
    pub fn host_configs(&self) -> Vec<msgs::ipc::iceoryx2::config::Config> {
        (0..self.hosts).filter_map(|h| msgs::ipc::run_config_on(&self.name, h).ok()).collect()
    }

    /// The node `node` of this process on host 0, the orchestrator's.
    pub fn node(&self, node: &str) -> Result<msgs::ipc::Bus, msgs::ipc::IpcError> {
        msgs::ipc::Bus::new_on(&self.name, node, 0)
    }

    /// The exclusive right to run under this name (a live run of it: `IpcError::RunInUse`).
    pub fn lock(&self) -> Result<msgs::ipc::RunLock, msgs::ipc::IpcError> {
        msgs::ipc::RunLock::acquire(&self.name)
    }

    /// Remove the run's files (no process of it may be alive); how many.
    pub fn remove_files(&self) -> usize {
        msgs::ipc::remove_run_files(&self.name)
    }

    /// The run's files in `/dev/shm`: how many, their memory, their mapped size.
    pub fn shm_usage(&self) -> (usize, u64, u64) {
        msgs::ipc::shm_usage(&self.name)
    }

    /// The run's iceoryx2 services, ports and connections now.
    pub fn census(&self) -> msgs::ipc::Census {
        msgs::ipc::census(&self.name)
    }
}

/// The options of `orchestrator run` (and `orchestrator plan-agents`), as parsed from the
/// command line: the one definition of every run option, its flag, default and help.
#[derive(Debug, Clone, clap::Args)]
pub struct RawRunOptions {
    /// Preset name (paper-50, paper-100, nav-100) or a TOML scenario file.
    #[arg(long, default_value = "paper-50")]
    pub scenario: String,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the number of steps (Nc).
    #[arg(long)]
    pub steps: Option<u32>,
    /// The run folder to write [default: RUNS_DIR/<scenario>-seed<seed>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where the run folder goes when --out is not given.
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Steps whose fields to dump, e.g. 1,50,185.
    #[arg(long)]
    pub dump_fields: Option<String>,
    /// How often the replay page's display copy of the fields is recorded: auto (every 50
    /// steps, rarer for long runs or big maps: at most 4 MiB), off, or every N steps.
    #[arg(long, default_value = "auto")]
    pub field_frames: String,
    /// Run every agent in this process (the reference run).
    #[arg(long)]
    pub in_process: bool,
    /// Tiling AxB (default 2x2 multi-process, 1x1 in-process).
    #[arg(long)]
    pub tiles: Option<String>,
    /// pheromone (the paper) or exhaustive (the boustrophedon baseline).
    #[arg(long, value_enum)]
    pub strategy: Option<StrategyArg>,
    /// Override any scalar scenario key: --param p_random=0.1 (repeatable).
    #[arg(long = "param")]
    pub params: Vec<String>,
    /// Overwrite a non-empty run folder (only a run folder: one with world.json).
    #[arg(long)]
    pub force: bool,
    /// Steps the place agents may run ahead of the recorder (multi-process).
    #[arg(long, default_value_t = DEFAULT_LOOKAHEAD)]
    pub lookahead: u32,
    /// The Linux scheduling policy of every process of a multi-process run. batch: a woken
    /// process does not preempt a running one (3 fewer context switches a step on paper-100
    /// with 4x4 tiles, a few per cent faster than other); fifo: real-time, each process runs
    /// until it waits (about a third faster than other; needs CAP_SYS_NICE or `ulimit -r` of
    /// at least 1). The run folder is the same whatever the policy (`bench --compare-sched`).
    #[arg(long, value_enum, default_value_t = SchedArg::Batch)]
    pub sched: SchedArg,
    /// Name of the run (its iceoryx2 namespace); default derived from pid and seed.
    #[arg(long, value_parser = msgs::service::check_run_name)]
    pub run_name: Option<String>,
    /// Folder of the place-agent and uav-agent binaries (default: beside this one).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Do not start the agents: a launch script starts them (see launch-scripts/run.sh).
    #[arg(long)]
    pub external_agents: bool,
    /// Do not restart a UAV that dies: the swarm carries on without it (event agent_lost).
    #[arg(long)]
    pub no_respawn: bool,
    /// Keep no copies of the place agents' state (faster; a dying place agent ends the run).
    #[arg(long)]
    pub no_checkpoints: bool,
    /// Fault injection: SIGKILL a random place agent or UAV every N recorded steps.
    #[arg(long, default_value_t = 0)]
    pub chaos_every: u32,
    /// Seed of the victim choice of --chaos-every.
    #[arg(long, default_value_t = 1)]
    pub chaos_seed: u64,
    /// Seconds without a recorded step before a multi-process run is aborted.
    #[arg(long, default_value_t = 30)]
    pub stall_timeout_s: u32,
    /// Navigation: how the leader reads the pheromones, vector (Eqs. 12-15) or scalar.
    #[arg(long, value_enum)]
    pub leader: Option<LeaderArg>,
    /// A planned failure: lose the last K UAVs (no respawn) after step --lose-at.
    #[arg(long, default_value_t = 0)]
    pub lose_uavs: u32,
    /// The step after which --lose-uavs takes effect.
    #[arg(long, default_value_t = 0)]
    pub lose_at: u32,
    /// Refuse a run estimated to need more memory than this (MiB); default: half of the
    /// machine's memory.
    #[arg(long)]
    pub max_memory_mib: Option<u64>,
    /// No progress bar even on a terminal.
    #[arg(long)]
    pub quiet: bool,
    /// Spread the run over N hosts: the tile columns are cut into N blocks, each host has its
    /// own iceoryx2 namespace, and one gateway per host forwards what crosses over Zenoh.
    #[arg(long, default_value_t = 1)]
    pub hosts: u16,
    /// Start host h's processes in the Linux network namespace PREFIX<h> (`ip netns exec`;
    /// launch-scripts/run-hosts.sh makes them). Default: every host on this namespace.
    #[arg(long)]
    pub host_netns: Option<String>,
    /// Host 0's address, where its gateway (the Zenoh router) listens for the others.
    #[arg(long, default_value = "127.0.0.1")]
    pub router_addr: String,
    /// The router's TCP port (0: a free one, chosen at start).
    #[arg(long, default_value_t = 0)]
    pub router_port: u16,
}

impl Default for RawRunOptions {
    /// What an empty command line gives (`tests::the_default_is_an_empty_command_line`).
    fn default() -> Self {
        RawRunOptions {
            scenario: "paper-50".into(),
            seed: None,
            steps: None,
            out: None,
            runs_dir: "runs".into(),
            dump_fields: None,
            field_frames: "auto".into(),
            in_process: false,
            tiles: None,
            strategy: None,
            params: Vec::new(),
            force: false,
            lookahead: DEFAULT_LOOKAHEAD,
            sched: SchedArg::Batch,
            run_name: None,
            bin_dir: None,
            external_agents: false,
            no_respawn: false,
            no_checkpoints: false,
            chaos_every: 0,
            chaos_seed: 1,
            stall_timeout_s: 30,
            leader: None,
            lose_uavs: 0,
            lose_at: 0,
            max_memory_mib: None,
            quiet: false,
            hosts: 1,
            host_netns: None,
            router_addr: "127.0.0.1".into(),
            router_port: 0,
        }
    }
}

/// Apply `--param key=value` overrides, in order; each is checked by [`Scenario::with_param`].
pub fn apply_params(mut scenario: Scenario, params: &[String]) -> Result<Scenario, msgs::ScenarioError> {
    for p in params {
        let (k, v) = p.split_once('=').ok_or_else(|| msgs::ScenarioError::Invalid {
            key: p.clone(),
            value: String::new(),
            reason: "expected key=value".into(),
        })?;
        scenario = scenario.with_param(k.trim(), v.trim())?;
    }
    Ok(scenario)
}

/// Parse `1,50,185` into sorted, unique steps within `1..=steps`.
pub fn parse_dump_steps(s: &str, steps: u32) -> Result<Vec<u32>, UsageError> {
    let mut v = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let n: u32 = part.parse().map_err(|_| UsageError::DumpSyntax(part.to_string()))?;
        if n < 1 || n > steps {
            return Err(UsageError::DumpRange { step: n, steps });
        }
        v.push(n);
    }
    v.sort_unstable();
    v.dedup();
    Ok(v)
}

impl RawRunOptions {
    pub fn check(self) -> Result<RunOptions, UsageError> {
        let mut scenario = Scenario::load(&self.scenario)?;
        if let Some(seed) = self.seed {
            scenario.seed = seed;
            scenario.validate()?; // a seed TOML cannot hold, before any key is re-read
        }
        if let Some(st) = self.strategy {
            scenario.strategy = st.into();
        }
        scenario = apply_params(scenario, &self.params)?;
        if let Some(l) = self.leader {
            scenario.leader = l.into();
            if !scenario.navigates() {
                return Err(UsageError::LeaderWithoutNavigation(scenario.leader.name().to_string(), scenario.name.clone()));
            }
        }
        if let Some(steps) = self.steps {
            if steps < 1 {
                return Err(UsageError::Steps(steps));
            }
            scenario.steps = steps;
        }
        scenario.validate()?; // the overrides above are checked as the scenario's keys
        let steps = scenario.steps;
        let n = scenario.n_uavs();
        let lose_uavs: Vec<u16> = if self.lose_uavs == 0 && self.lose_at == 0 {
            Vec::new()
        } else {
            if self.lose_uavs == 0 || self.lose_uavs as usize >= n {
                return Err(UsageError::LoseUavs { k: self.lose_uavs, n });
            }
            if self.lose_at < 1 || self.lose_at > steps {
                return Err(UsageError::LoseAt { at: self.lose_at, steps });
            }
            // the last ids: never the leader of a navigation
            (n - self.lose_uavs as usize..n).map(|k| k as u16).collect()
        };
        let dump_steps = match &self.dump_fields {
            Some(s) => parse_dump_steps(s, steps)?,
            None => Vec::new(),
        };
        let frame_every = match self.field_frames.trim() {
            "auto" => crate::frames::auto_every(steps, scenario.bounds().area(), scenario.navigates()),
            "off" => 0,
            n => n.parse::<u32>().ok().filter(|&n| n >= 1).ok_or_else(|| UsageError::FieldFrames(self.field_frames.clone()))?,
        };
        let frame_steps = crate::frames::frame_steps(steps, frame_every);
        let tiles_spec = match &self.tiles {
            Some(t) => Tiling::parse_spec(t)?,
            None if self.in_process => (1, 1),
            None => (2, 2),
        };
        let margin = place_agent::TileParams::from_scenario(&scenario).move_margin();
        // In-process any cut works; processes exchange borders with their 8 neighbours only,
        // so every tile must be at least as wide as the halo and the move margin.
        let min = if self.in_process { 1 } else { margin };
        let tiling = Tiling::even(scenario.width, scenario.height, tiles_spec.0, tiles_spec.1, min)?;
        if self.stall_timeout_s < 1 {
            return Err(UsageError::StallTimeout(self.stall_timeout_s));
        }
        if !(1..=64).contains(&self.lookahead) {
            return Err(UsageError::Lookahead(self.lookahead));
        }
        if self.hosts > 1 && (self.in_process || self.external_agents) {
            return Err(UsageError::HostsMode(self.hosts));
        }
        msgs::hosts::check(self.hosts, &tiling)?;
        let router_addr: std::net::IpAddr = self.router_addr.parse().map_err(|_| UsageError::RouterAddr(self.router_addr.clone()))?;
        if let Some(p) = &self.host_netns {
            if p.is_empty() || p.len() > 32 || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
                return Err(UsageError::HostNetns(p.clone()));
            }
        }
        let shape = crate::runtime::budget::Shape {
            scenario: &scenario,
            tiling: &tiling,
            steps,
            dump_steps: dump_steps.len(),
            frames: frame_steps.len(),
            in_process: self.in_process,
            lookahead: self.lookahead,
        };
        crate::runtime::budget::check(&shape, self.max_memory_mib)?;
        let run_name = self.run_name.unwrap_or_else(|| format!("r{}_{}", std::process::id(), scenario.seed));
        let max = msgs::ipc::max_run_name_len(self.hosts);
        if run_name.len() > max {
            return Err(UsageError::RunNameTooLong { len: run_name.len(), name: run_name, max, hosts: self.hosts });
        }
        let namespace = RunNamespace::new(run_name, self.hosts);
        let out = self.out.unwrap_or_else(|| {
            let stem = std::path::Path::new(&self.scenario).file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
            self.runs_dir.join(format!("{stem}-seed{}", scenario.seed))
        });
        let multi = MultiOptions {
            spawn: !self.external_agents,
            respawn_uavs: !self.no_respawn,
            restart_places: !self.no_checkpoints,
            chaos_every: self.chaos_every,
            stall_timeout: std::time::Duration::from_secs(self.stall_timeout_s.into()),
            chaos_seed: self.chaos_seed,
            sched: self.sched.into(),
            hosts: HostOptions { hosts: self.hosts, netns: self.host_netns.clone(), router_addr, router_port: self.router_port },
            ..Default::default()
        };
        Ok(RunOptions {
            scenario,
            steps,
            out,
            dump_steps,
            frame_steps,
            tiling,
            tiles_spec,
            in_process: self.in_process,
            force: self.force,
            lookahead: self.lookahead,
            namespace,
            bin_dir: self.bin_dir,
            progress: !self.quiet,
            multi,
            lose_at: if lose_uavs.is_empty() { 0 } else { self.lose_at },
            lose_uavs,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        raw: RawRunOptions,
    }

    #[test]
    fn the_default_is_an_empty_command_line() {
        let parsed = Cli::parse_from(["run"]).raw;
        assert_eq!(format!("{parsed:?}"), format!("{:?}", RawRunOptions::default()));
    }

    #[test]
    fn the_multi_process_options_are_built_in_check() {
        let raw = Cli::parse_from([
            "run",
            "--external-agents",
            "--no-respawn",
            "--chaos-every",
            "7",
            "--stall-timeout-s",
            "3",
            "--strategy",
            "exhaustive",
        ])
        .raw;
        let o = raw.check().unwrap();
        assert!(!o.multi.spawn && !o.multi.respawn_uavs && o.multi.restart_places);
        assert_eq!((o.multi.chaos_every, o.multi.stall_timeout), (7, std::time::Duration::from_secs(3)));
        assert_eq!(o.scenario.strategy, Strategy::Exhaustive);
        assert_eq!(o.out, PathBuf::from("runs/paper-50-seed1"));
        assert!(Cli::try_parse_from(["run", "--strategy", "greedy"]).unwrap_err().to_string().contains("greedy"));
        assert!(Cli::try_parse_from(["run", "--leader", "sideways"]).unwrap_err().to_string().contains("sideways"));
    }

    /// What run.sh reads to start the agents itself.
    #[test]
    fn host_options_are_checked_and_name_the_bad_value() {
        let check = |args: &[&str]| {
            let mut v = vec!["run"];
            v.extend_from_slice(args);
            Cli::parse_from(v).raw.check()
        };
        let e = check(&["--tiles", "2x2", "--hosts", "3"]).unwrap_err().to_string();
        assert!(e.contains("--hosts 3") && e.contains("2 columns"), "{e}");
        let e = check(&["--hosts", "2", "--in-process"]).unwrap_err().to_string();
        assert!(e.contains("--hosts 2") && e.contains("multi-process"), "{e}");
        let e = check(&["--hosts", "2", "--router-addr", "nowhere"]).unwrap_err().to_string();
        assert!(e.contains("`nowhere`"), "{e}");
        let e = check(&["--hosts", "2", "--host-netns", "a b"]).unwrap_err().to_string();
        assert!(e.contains("`a b`"), "{e}");
        let o =
            check(&["--tiles", "4x2", "--hosts", "4", "--host-netns", "ns", "--router-addr", "10.1.2.1", "--router-port", "7000"]).unwrap();
        assert_eq!(o.multi.hosts.hosts, 4);
        assert_eq!(o.multi.hosts.netns.as_deref(), Some("ns"));
        assert_eq!(o.multi.hosts.router_addr.to_string(), "10.1.2.1");
        assert_eq!(o.multi.hosts.router_port, 7000);
    }

    #[test]
    fn the_run_namespace_is_its_name_over_every_host() {
        let o = Cli::parse_from(["run", "--run-name", "p1", "--tiles", "2x1", "--hosts", "2"]).raw.check().unwrap();
        assert_eq!(o.namespace, RunNamespace::new("p1".into(), 2));
        assert_eq!(o.namespace.name(), "p1");
        assert_eq!(o.namespace.host_configs().len(), 2, "one configuration a host");
        let o = Cli::parse_from(["run", "--seed", "3"]).raw.check().unwrap();
        assert_eq!(o.namespace.name(), format!("r{}_3", std::process::id()), "by default the pid and the seed");
        assert_eq!(o.namespace.host_configs().len(), 1);
    }

    #[test]
    fn the_agent_plan_names_every_tile_and_uav() {
        let raw = Cli::parse_from(["run", "--tiles", "2x1", "--run-name", "p1", "--out", "/tmp/x"]).raw;
        let plan = crate::runtime::run::agent_plan(&raw.check().unwrap());
        let want =
            "run_name p1\nout /tmp/x\nplace 0,0\nplace 1,0\n".to_string() + &(0..8).map(|k| format!("uav {k}\n")).collect::<String>();
        assert_eq!(plan, want);
    }
}
