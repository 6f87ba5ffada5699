//! The iceoryx2 adapter every process uses: one per-run configuration (prefix and limits),
//! one place where every service is opened with its limits, and typed send/receive helpers
//! over postcard bytes. Enabled with the `ipc` feature.
//!
//! Limits are derived from the run's size ([`Limits::for_run`]), which every agent knows from
//! the [`crate::RunConfig`] before it opens any service but `config`; so every process asks
//! for the same limits and no opener is refused.
//!
//! By job: `ports` (the run's namespace, the bus, where every service is opened, and the
//! typed ports), `wait` (how a process sleeps: [`Waiter`], [`Doorbell`], the termination
//! pipe), `os` (scheduling policy, signals, other processes), `files` (the run lock, the
//! run's files and what dead processes left), `handshake` (the run token and the hello that
//! fetches the run's configuration). Every item is re-exported here.

mod code_pages;
mod files;
mod handshake;
mod os;
mod ports;
mod wait;

pub use crate::service::Kind;
pub use iceoryx2;

pub use code_pages::{huge_code, pmd_mapped, HugeCode};
pub use files::{
    census, claim_namespace, cleanup_dead_in, ensure_private_dir, ensure_user_dir, foreign_files, lock_path, max_run_name_len,
    remove_run_files, shm_usage, status_path, status_paths, user_dir, Census, Member, RunLock,
};
pub use handshake::{announce_ready, fetch_config, new_run_token, run_token, TOKEN_VAR};
pub use os::{
    cpu_of, cpu_of_self, exe_name, ignore_stray_signals, kill_self, may_use, process_alive, process_setup, raise_this_thread, sched_of,
    set_sched, terminate, MachineCpu, ProcessWatch,
};
pub use ports::{
    connect, drain_events, host_from_env, namespace, notify, run_config, run_config_on, Bus, Client, ClientId, Incoming, Limits, Listener,
    Notifier, Publisher, PublisherId, Reply, Request, RunBus, Server, Subscriber, Svc, EVENT_ID_MAX, HOST_VAR, PROXY_SPARE, SPARE,
    VIEW_BUFFER, VIEW_WATCHERS,
};
pub use wait::{
    termination_pipe, termination_requested, Doorbell, Flow, WaitStats, Waiter, Wake, AGENT_TICK, IDLE_TICK, TERMINATION_SIGNALS,
};

use crate::WireError;
use std::time::Duration;

/// An iceoryx2 failure, naming the service or resource.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("iceoryx2 {what} `{name}`: {detail}")]
    Port { what: &'static str, name: String, detail: String },
    #[error("no orchestrator serves run `{run}` (service `{name}` not found after {waited:?})")]
    NoOrchestrator { run: String, name: String, waited: Duration },
    #[error("run name `{run}` is in use by a live run; choose another --run-name (nothing was touched)")]
    RunInUse { run: String },
    #[error("request on `{name}` timed out after {waited:?}")]
    Timeout { name: String, waited: Duration },
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error("scheduling policy `{policy}` refused: {why}{hint}")]
    Sched { policy: &'static str, why: String, hint: &'static str },
    #[error("{path}: {detail}")]
    UnsafeDir { path: String, detail: String },
    #[error("run `{run}`: {path} belongs to uid {uid}, another user, and cannot be removed; choose another --run-name")]
    Foreign { run: String, path: String, uid: u32 },
}

fn port_err(what: &'static str, name: &str, e: impl std::fmt::Debug) -> IpcError {
    IpcError::Port { what, name: name.to_string(), detail: format!("{e:?}") }
}
