//! What a run is asked to do, checked before anything is written.

use msgs::{Scenario, Strategy, Tiling};
use std::path::PathBuf;

/// Bad input from the user: exit code 2, nothing written.
#[derive(Debug, thiserror::Error)]
pub enum UsageError {
    #[error(transparent)]
    Scenario(#[from] msgs::ScenarioError),
    #[error(transparent)]
    Tiling(#[from] msgs::grid::TilingError),
    #[error("--dump-fields: `{0}` is not a step number")]
    DumpSyntax(String),
    #[error("--dump-fields: step {step} is outside 1..={steps}")]
    DumpRange { step: u32, steps: u32 },
    #[error("--steps {0}: must be at least 1")]
    Steps(u32),
    #[error("--strategy `{0}`: expected pheromone or exhaustive")]
    Strategy(String),
    #[error("--lookahead {0}: must lie in 1..=64")]
    Lookahead(u32),
    #[error("--stall-timeout-s {0}: must be at least 1")]
    StallTimeout(u32),
    #[error("--leader `{0}`: expected vector or scalar")]
    Leader(String),
    #[error("--leader {0}: scenario `{1}` does not navigate (its mission is detect)")]
    LeaderWithoutNavigation(String, String),
    #[error("--lose-uavs {k}: must lie in 1..{n} (the scenario has {n} UAVs and one must remain)")]
    LoseUavs { k: u32, n: usize },
    #[error("--lose-at {at}: must lie in 1..={steps} (and --lose-uavs must be given)")]
    LoseAt { at: u32, steps: u32 },
    #[error(transparent)]
    Memory(#[from] crate::runtime::budget::MemoryError),
}

/// A checked run request.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub scenario: Scenario,
    pub steps: u32,
    pub out: PathBuf,
    pub dump_steps: Vec<u32>,
    pub tiling: Tiling,
    pub tiles_spec: (i32, i32),
    pub in_process: bool,
    pub force: bool,
    pub lookahead: u32,
    /// The run's name: its iceoryx2 prefix and the run id in every message.
    pub run_name: String,
    /// Where the agent binaries are (multi-process).
    pub bin_dir: Option<PathBuf>,
    pub progress: bool,
    /// A launch script starts the agents; the orchestrator only waits for their hello.
    pub external_agents: bool,
    /// A UAV that dies is not restarted: the swarm carries on without it.
    pub no_respawn: bool,
    /// Keep no copies of the place agents' state: a place agent that dies ends the run.
    pub no_checkpoints: bool,
    /// Kill a random agent every this many recorded steps (0: never).
    pub chaos_every: u32,
    pub chaos_seed: u64,
    /// Seconds without a recorded step before the run is aborted.
    pub stall_timeout_s: u32,
    /// A planned failure: the UAVs `lose_uavs` are lost after step `lose_at` (0: none).
    pub lose_at: u32,
    pub lose_uavs: Vec<u16>,
}

/// The raw options of `orchestrator run`, as parsed from the command line.
#[derive(Debug, Clone, Default)]
pub struct RawRunOptions {
    pub scenario: String,
    pub seed: Option<u64>,
    pub steps: Option<u32>,
    pub out: PathBuf,
    pub dump_fields: Option<String>,
    pub tiles: Option<String>,
    pub strategy: Option<String>,
    pub params: Vec<String>,
    pub in_process: bool,
    pub force: bool,
    pub lookahead: u32,
    pub run_name: Option<String>,
    pub bin_dir: Option<PathBuf>,
    pub progress: bool,
    pub external_agents: bool,
    pub no_respawn: bool,
    pub no_checkpoints: bool,
    pub chaos_every: u32,
    pub chaos_seed: u64,
    pub stall_timeout_s: u32,
    /// `vector` or `scalar` (navigation).
    pub leader: Option<String>,
    pub lose_uavs: u32,
    pub lose_at: u32,
    /// Refuse a run estimated to need more (MiB); default half of the machine's memory.
    pub max_memory_mib: Option<u64>,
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
        if let Some(st) = &self.strategy {
            scenario.strategy = Strategy::parse(st).ok_or_else(|| UsageError::Strategy(st.clone()))?;
        }
        scenario = apply_params(scenario, &self.params)?;
        if let Some(l) = &self.leader {
            scenario.leader = msgs::scenario::LeaderMode::parse(l).ok_or_else(|| UsageError::Leader(l.clone()))?;
            if !scenario.navigates() {
                return Err(UsageError::LeaderWithoutNavigation(l.clone(), scenario.name.clone()));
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
        let shape = crate::runtime::budget::Shape {
            scenario: &scenario,
            tiling: &tiling,
            steps,
            dump_steps: dump_steps.len(),
            in_process: self.in_process,
            lookahead: self.lookahead,
        };
        crate::runtime::budget::check(&shape, self.max_memory_mib)?;
        let run_name = self.run_name.unwrap_or_else(|| format!("r{}_{}", std::process::id(), scenario.seed));
        Ok(RunOptions {
            scenario,
            steps,
            out: self.out,
            dump_steps,
            tiling,
            tiles_spec,
            in_process: self.in_process,
            force: self.force,
            lookahead: self.lookahead,
            run_name,
            bin_dir: self.bin_dir,
            progress: self.progress,
            external_agents: self.external_agents,
            no_respawn: self.no_respawn,
            no_checkpoints: self.no_checkpoints,
            chaos_every: self.chaos_every,
            chaos_seed: self.chaos_seed,
            stall_timeout_s: self.stall_timeout_s,
            lose_at: if lose_uavs.is_empty() { 0 } else { self.lose_at },
            lose_uavs,
        })
    }
}
