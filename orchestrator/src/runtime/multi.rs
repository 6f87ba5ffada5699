//! The multi-process run: one OS process per place agent and per UAV, over iceoryx2.
//!
//! The orchestrator keeps the step clock (`Control::RunUntil`, a window of `lookahead` steps
//! ahead of the last recorded step), hands every agent the run configuration, merges the
//! place agents' step reports into the run folder, and supervises: an agent that exits
//! early, a handshake that does not complete, or a step that makes no progress ends the run
//! with an error that names the agent ([`crate::runtime::supervisor`]). Whatever happens,
//! every agent is ended and the run's shared-memory files are removed.

use crate::runtime::children::Children;
use crate::runtime::config::RunOptions;
use crate::runtime::record::claim_dir;
use crate::runtime::run::Finished;
use crate::runtime::supervisor::Supervisor;
use anyhow::{Context, Result};
use msgs::ipc;
use std::time::Duration;
use tracing::info;

/// Options only the multi-process run has.
#[derive(Debug, Clone)]
pub struct MultiOptions {
    /// Start the agents here (false: a launch script starts them).
    pub spawn: bool,
    /// How long the start-up may go without any agent saying hello or ready (a live agent
    /// that is merely slow keeps it going; a dead one is noticed by its pid).
    pub handshake_timeout: Duration,
    /// How long a step may make no progress before the run is aborted.
    pub stall_timeout: Duration,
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
            handshake_timeout: Duration::from_secs(20),
            stall_timeout: Duration::from_secs(30),
            respawn_uavs: true,
            restart_places: true,
            chaos_every: 0,
            chaos_seed: 1,
            sched: msgs::Sched::default(),
            hosts: HostOptions::default(),
        }
    }
}

pub fn run_multi_process(o: &RunOptions, m: &MultiOptions) -> Result<Finished> {
    // First of all, before any file is touched: no other live run may have this name.
    let _lock = ipc::RunLock::acquire(&o.run_name)?;
    // What a dead run of this name left behind is removed by iceoryx2's own dead-node
    // cleanup when our node is created; files are never deleted here, since a watcher of
    // this name may already be waiting on them.
    // The policy goes to this process first (the agents it starts set it for themselves from
    // their configuration once ready; a real-time one is not inherited): a policy it may not
    // use fails here, before anything was started. It is given back once the agents are gone.
    let own_sched = ipc::sched_of(std::process::id());
    ipc::set_sched(m.sched).with_context(|| format!("--sched {}", m.sched.name()))?;
    let claim = claim_dir(&o.out, o.force)?;
    let mut children = Children::default();
    let result = Supervisor::start(o, m, &mut children).and_then(|(s, waiter)| s.run(waiter));
    // Whatever happened: end every agent, then remove the run's shared-memory files.
    children.finish(Duration::from_secs(5));
    drop(children);
    if let Some(p) = own_sched {
        let _ = ipc::set_sched(p);
    }
    let removed = ipc::remove_run_files(&o.run_name);
    info!(removed, run = %o.run_name, "removed the run's iceoryx2 files");
    Ok(Finished { summary: result?, claim })
}
