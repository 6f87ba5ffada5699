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

/// The multi-process run: every place agent and UAV its own process.
pub fn run_multi_process(o: &RunOptions) -> Result<Finished> {
    // First of all, before any file is touched: no other live run may have this name.
    let _lock = o.namespace.lock()?;
    // No file of the namespace may be another user's (removed as root, refused otherwise),
    // and this process is a member of the run until its files are gone (ipc::Member).
    msgs::ipc::claim_namespace(o.namespace.name())?;
    let _member = msgs::ipc::Member::join(o.namespace.name())?;
    // What a dead run of this name left behind is removed by iceoryx2's own dead-node
    // cleanup when our node is created; files are never deleted here, since a watcher of
    // this name may already be waiting on them.
    // The policy goes to this process first (the agents it starts set it for themselves from
    // their configuration once ready; a real-time one is not inherited): a policy it may not
    // use fails here, before anything was started. It is given back once the agents are gone.
    let own_sched = ipc::sched_of(std::process::id());
    ipc::set_sched(o.multi.sched).with_context(|| format!("--sched {}", o.multi.sched.name()))?;
    let claim = claim_dir(&o.out, o.force)?;
    let mut children = Children::default();
    let result = Supervisor::start(o, &mut children).and_then(|(s, waiter)| s.run(waiter));
    // Whatever happened: end every agent, then remove the run's shared-memory files.
    children.finish(Duration::from_secs(5));
    drop(children);
    if let Some(p) = own_sched {
        let _ = ipc::set_sched(p);
    }
    let removed = o.namespace.remove_files();
    info!(removed, run = %o.namespace.name(), "removed the run's iceoryx2 files");
    Ok(Finished { summary: result?, claim })
}
