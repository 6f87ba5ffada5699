//! The run's files: the lock on its name, removing what it leaves in `/dev/shm` and the
//! iceoryx2 root (all of it, or what dead processes left), and counting them.

use super::{Bus, IpcError, Svc, ROOT_PATH};
use crate::service;
use iceoryx2::prelude::*;
use std::path::Path;

/// The exclusive right to run `run_name`: an advisory lock (`flock`) on
/// `/tmp/iceoryx2/locks/<prefix>lock`, which the kernel releases when the holder dies, so a
/// name freed by a SIGKILL can be reused at once. The file is never removed (removing a
/// lock file races with the next locker); [`remove_run_files`] does not touch it.
pub struct RunLock {
    _file: std::fs::File,
}

impl RunLock {
    pub fn acquire(run_name: &str) -> Result<RunLock, IpcError> {
        let dir = Path::new("/tmp/iceoryx2/locks");
        let path = dir.join(format!("{}lock", service::iox_prefix(run_name)));
        let err = |detail: String| IpcError::Port { what: "run lock", name: path.display().to_string(), detail };
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
        let file = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path).map_err(|e| err(e.to_string()))?;
        if !super::os::try_lock_exclusive(&file) {
            return Err(IpcError::RunInUse { run: run_name.to_string() });
        }
        Ok(RunLock { _file: file })
    }
}

/// An agent that found no orchestrator for `run_name` leaves nothing behind: if no live run
/// holds the name (its [`RunLock`] can be taken), the files its own node made are removed.
/// Call after the agent's [`Bus`] is dropped.
pub fn tidy_after_no_orchestrator(run_name: &str) {
    if let Ok(_lock) = RunLock::acquire(run_name) {
        remove_run_files(run_name);
    }
}

/// Remove every file of run `run_name` from `/dev/shm` and the iceoryx2 root ([`ROOT_PATH`]). Call only when no
/// process of the run is alive. Returns the number of files removed.
pub fn remove_run_files(run_name: &str) -> usize {
    let prefix = service::iox_prefix(run_name);
    let mut n = 0;
    let mut rm_prefixed = |dir: &Path| {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) && std::fs::remove_file(e.path()).is_ok() {
                    n += 1;
                }
            }
        }
    };
    rm_prefixed(Path::new("/dev/shm"));
    // host 0's root, and every other host's (`namespace`): their files carry the run's
    // prefix too
    let mut roots = vec![std::path::PathBuf::from(ROOT_PATH)];
    if let Ok(rd) = std::fs::read_dir(ROOT_PATH) {
        roots.extend(
            rd.flatten().map(|e| e.path()).filter(|p| p.is_dir() && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('h'))),
        );
    }
    for root in &roots {
        rm_prefixed(root);
        rm_prefixed(&root.join("services"));
        rm_prefixed(&root.join("nodes"));
        if let Ok(rd) = std::fs::read_dir(root.join("nodes")) {
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    rm_prefixed(&p);
                    let _ = std::fs::remove_dir(&p); // only if now empty
                }
            }
        }
    }
    n
}

/// The run's files in `/dev/shm`: their number, the memory they occupy (allocated
/// blocks) and their mapped size (most of which is never touched).
pub fn shm_usage(run_name: &str) -> (usize, u64, u64) {
    use std::os::unix::fs::MetadataExt;
    let prefix = service::iox_prefix(run_name);
    let (mut files, mut used, mut mapped) = (0, 0, 0);
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                files += 1;
                if let Ok(m) = e.metadata() {
                    used += m.blocks() * 512;
                    mapped += m.len();
                }
            }
        }
    }
    (files, used, mapped)
}

/// How many iceoryx2 services, ports and connections run `run_name` has now, counted from
/// the files iceoryx2 keeps for them: a `.service` file per service and a `.port_tag` per
/// port under [`ROOT_PATH`], a `.connection` segment per sender-receiver pair of ports in
/// `/dev/shm`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Census {
    pub services: u64,
    pub ports: u64,
    pub connections: u64,
}

pub fn census(run_name: &str) -> Census {
    let prefix = service::iox_prefix(run_name);
    let mut c = Census::default();
    let mut dirs = vec![std::path::PathBuf::from(ROOT_PATH), std::path::PathBuf::from("/dev/shm")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().starts_with(ROOT_PATH) && e.file_type().is_ok_and(|t| t.is_dir()) {
                dirs.push(e.path());
            }
            if !name.starts_with(&prefix) {
                continue;
            }
            match name.rsplit('.').next() {
                Some("service") => c.services += 1,
                Some("port_tag") => c.ports += 1,
                Some("connection") => c.connections += 1,
                _ => {}
            }
        }
    }
    c
}

impl Bus {
    /// Remove what dead processes of this run left behind (cheap when there are none).
    pub fn cleanup_dead(&self) -> usize {
        cleanup_dead_in(&self.cfg)
    }
}

/// Remove what dead processes left in the namespace of `cfg` (another host's, say).
pub fn cleanup_dead_in(cfg: &Config) -> usize {
    {
        let mut removed = 0;
        let _ = Node::<Svc>::list(cfg, |state| {
            if let NodeState::Dead(view) = state {
                if view.try_remove_stale_resources().is_ok() {
                    removed += 1;
                }
            }
            CallbackProgression::Continue
        });
        removed
    }
}
