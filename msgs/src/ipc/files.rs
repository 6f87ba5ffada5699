//! The run's files: this user's folder of runs, the lock on a run's name and the lock its
//! members share, removing what a run leaves in `/dev/shm` and the iceoryx2 root (all of it,
//! or what dead processes left), and counting them.
//!
//! Other users of the machine (ARCHITECTURE.md, "Other users of the machine"): everything a
//! run makes outside `/dev/shm`'s flat namespace lives in [`user_dir`], mode 0700; before a
//! run starts, files of its namespace that another user owns are removed (as root) or
//! refused ([`claim_namespace`]).

use super::{Bus, IpcError, Svc};
use crate::service;
use iceoryx2::prelude::*;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// This user's folder of runs, `/dev/shm/swarm-<uid>/` (effective uid): the iceoryx2 root of
/// host 0 (on tmpfs beside the shared memory, not under `/tmp`, a disk here: creating a port
/// writes and fsyncs tag files, and UAVs and tiles open ports as the UAVs roam), host
/// `h`'s root `h<h>/` and the run locks `locks/`. `iox2` (the CLI) finds a run through a
/// `config/iceoryx2.toml` with `root-path-unix` set to it.
pub fn user_dir() -> &'static str {
    static DIR: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    // SAFETY: geteuid has no preconditions and cannot fail.
    DIR.get_or_init(|| format!("/dev/shm/swarm-{}/", unsafe { libc::geteuid() }))
}

/// Make `dir` (mode 0700) if it is missing, then check that it is a directory of this user
/// that nobody else may enter: another user's folder, a symbolic link or one open to others
/// is refused, naming its owner and mode, never used.
pub fn ensure_private_dir(dir: &Path) -> Result<(), IpcError> {
    let err = |detail: String| IpcError::UnsafeDir { path: dir.display().to_string(), detail };
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(err(e.to_string())),
    }
    let m = std::fs::symlink_metadata(dir).map_err(|e| err(e.to_string()))?;
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    if !m.file_type().is_dir() {
        return Err(err("not a directory".into()));
    }
    if m.uid() != me {
        return Err(err(format!("owned by uid {}, not by this user (uid {me}); remove it or run as its owner", m.uid())));
    }
    if m.mode() & 0o077 != 0 {
        return Err(err(format!("mode {:o} lets other users in; it must be 0700 (chmod 700 it)", m.mode() & 0o7777)));
    }
    Ok(())
}

/// [`user_dir`], made and checked ([`ensure_private_dir`]).
pub fn ensure_user_dir() -> Result<&'static str, IpcError> {
    ensure_private_dir(Path::new(user_dir()))?;
    Ok(user_dir())
}

/// Where the run locks live: `user_dir()/locks/`, made and checked.
fn locks_dir() -> Result<PathBuf, IpcError> {
    let dir = Path::new(ensure_user_dir()?).join("locks");
    ensure_private_dir(&dir)?;
    Ok(dir)
}

/// Where run `run_name` keeps its lock file `what` (`lock`, `members`, `status`):
/// `locks/<run>.<what>`, outside iceoryx2's names, so that no clean-up by prefix removes it.
pub fn lock_path(run_name: &str, what: &str) -> Result<PathBuf, IpcError> {
    let prefix = service::iox_prefix(run_name);
    let name = prefix.strip_prefix("iox2_").and_then(|p| p.strip_suffix('_')).unwrap_or(&prefix);
    Ok(locks_dir()?.join(format!("{name}.{what}")))
}

/// The lock file `what` of run `run_name` ([`lock_path`]), opened (made 0600 if missing).
fn lock_file(run_name: &str, what: &str) -> Result<(std::fs::File, PathBuf), IpcError> {
    let path = lock_path(run_name, what)?;
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .mode(0o600)
        .open(&path)
        .map_err(|e| IpcError::Port { what: "run lock", name: path.display().to_string(), detail: e.to_string() })?;
    Ok((file, path))
}

/// Where a live run says how it is (`locks/<run>.status`, written by its orchestrator; see
/// `orchestrator ps`).
pub fn status_path(run_name: &str) -> Result<PathBuf, IpcError> {
    lock_path(run_name, "status")
}

/// Every run status file of this user (live runs, and any a killed orchestrator left).
pub fn status_paths() -> Result<Vec<PathBuf>, IpcError> {
    let dir = locks_dir()?;
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| IpcError::Port { what: "run locks", name: dir.display().to_string(), detail: e.to_string() })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "status"))
        .collect();
    v.sort();
    Ok(v)
}

/// The longest run name whose iceoryx2 paths fit on every host of a run over `hosts` hosts,
/// for this user. The tightest is an event listener's trigger, `ROOT/PREFIX<listener
/// id>.event`, as a Unix socket, whose path must fit `sun_path` (108 bytes with its NUL);
/// the id is a `u128` in decimal, up to 39 digits. On Linux the vendored iceoryx2-cal makes
/// the trigger a FIFO, which only has to fit iceoryx2's 255-byte paths; the socket's bound
/// is kept, as upstream iceoryx2 (its own tools, other systems) still makes it a socket.
pub fn max_run_name_len(hosts: u16) -> usize {
    const SUN_PATH: usize = 108;
    const ID_DIGITS: usize = 39;
    let (prefix, root) = super::namespace("", hosts.max(1) - 1);
    (SUN_PATH - 1).saturating_sub(root.len() + prefix.len() + ID_DIGITS + ".event".len())
}

/// Whether `file`, locked, is still the file at `path`. A lock file is removed by the
/// process that holds it exclusively once it is done ([`RunLock`]'s drop, the last
/// [`Member`] out), so one that opened it just before the removal and locked it just after
/// holds a lock on a file nobody else can open any more: it must open the path again. With
/// that check, removing a held lock file keeps every lock exclusive
/// (`msgs/tests/run_locks.rs`), and `locks/` holds a file only for a run that is live or
/// whose last process was killed.
fn is_current(file: &std::fs::File, path: &Path) -> bool {
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// The exclusive right to run `run_name`: an advisory lock (`flock`) on
/// `user_dir()/locks/<run>.lock`, which the kernel releases when the holder dies, so a
/// name freed by a SIGKILL can be reused at once. The holder removes the file when it lets
/// go (see [`is_current`]); one a killed holder left is taken over as it is.
/// [`remove_run_files`] does not touch it.
pub struct RunLock {
    file: std::fs::File,
    path: PathBuf,
}

impl RunLock {
    pub fn acquire(run_name: &str) -> Result<RunLock, IpcError> {
        loop {
            let (file, path) = lock_file(run_name, "lock")?;
            if !super::os::try_lock_exclusive(&file) {
                return Err(IpcError::RunInUse { run: run_name.to_string() });
            }
            if is_current(&file, &path) {
                return Ok(RunLock { file, path });
            }
            // its last holder removed it between the open and the lock: open it again
        }
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // removed while still held: whoever opened it meanwhile sees that it is gone
        let _ = std::fs::remove_file(&self.path);
        super::os::unlock(&self.file);
    }
}

/// A process's membership of run `run_name`: a shared `flock` on `locks/<run>.members`, held
/// for as long as the process may have a node in the run. Dropped (after the process's
/// [`Bus`] is gone), it lets go and tries the lock exclusively: only the last member gets it,
/// and then, unless a live run holds the name ([`RunLock`]), it removes the run's files and
/// the members file. So whatever ends a run, its last process out leaves nothing behind.
pub struct Member {
    file: Option<std::fs::File>,
    path: PathBuf,
    run: String,
}

impl Member {
    pub fn join(run_name: &str) -> Result<Member, IpcError> {
        let t = std::time::Instant::now();
        loop {
            let (file, path) = lock_file(run_name, "members")?;
            // the last member out holds it exclusively for a moment while it tidies
            while !super::os::try_lock_shared(&file) {
                if t.elapsed() > std::time::Duration::from_secs(5) {
                    return Err(IpcError::Port {
                        what: "members lock",
                        name: path.display().to_string(),
                        detail: "held exclusively for 5 s".into(),
                    });
                }
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            if is_current(&file, &path) {
                return Ok(Member { file: Some(file), path, run: run_name.to_string() });
            }
            // the last member out removed it while this process waited: open it again
        }
    }
}

impl Drop for Member {
    fn drop(&mut self) {
        let Some(file) = self.file.take() else { return };
        super::os::unlock(&file);
        // the last member, of the file that is still the run's (another last member may
        // have tidied and removed it between the unlock and this lock)
        if super::os::try_lock_exclusive(&file) && is_current(&file, &self.path) {
            // the run's files only if no run holds the name (the orchestrator, the last
            // member of its own run, removes them itself while it holds it)
            if let Ok(_lock) = RunLock::acquire(&self.run) {
                let n = remove_run_files(&self.run);
                tracing::debug!(run = %self.run, removed = n, "the last process of the run removed its files");
            }
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Files of run `run_name`'s namespace in `/dev/shm` (whose names are flat, shared by
/// every user) that another user owns, with their owners.
pub fn foreign_files(run_name: &str) -> Vec<(PathBuf, u32)> {
    let prefix = service::iox_prefix(run_name);
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    let mut v = Vec::new();
    for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            if let Ok(m) = e.path().symlink_metadata() {
                if m.uid() != me {
                    v.push((e.path(), m.uid()));
                }
            }
        }
    }
    v
}

/// Before run `run_name` starts (its [`RunLock`] held): no file of its namespace may be
/// another user's. As root they are removed (returned: how many); otherwise the run is
/// refused, naming the first such file and its owner.
pub fn claim_namespace(run_name: &str) -> Result<usize, IpcError> {
    let foreign = foreign_files(run_name);
    // SAFETY: geteuid has no preconditions and cannot fail.
    let root = unsafe { libc::geteuid() } == 0;
    if let Some((path, uid)) = foreign.first().filter(|_| !root) {
        return Err(IpcError::Foreign { run: run_name.to_string(), path: path.display().to_string(), uid: *uid });
    }
    for (p, uid) in &foreign {
        tracing::warn!(path = %p.display(), uid, "removing another user's file from this run's namespace");
        let _ = std::fs::remove_file(p);
    }
    Ok(foreign.len())
}

/// Remove every file of run `run_name` from `/dev/shm` and the iceoryx2 roots ([`user_dir`]). Call only when no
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
    // the status a SIGKILLed orchestrator left (`orchestrator ps` drops such a file too);
    // not counted: it is no iceoryx2 file
    if let Ok(p) = status_path(run_name) {
        let _ = std::fs::remove_file(p);
    }
    // host 0's root, and every other host's (`namespace`): their files carry the run's
    // prefix too
    let mut roots = vec![std::path::PathBuf::from(user_dir())];
    if let Ok(rd) = std::fs::read_dir(user_dir()) {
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
/// port under the iceoryx2 roots ([`user_dir`]), a `.connection` segment per sender-receiver pair of ports in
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
    let mut dirs = vec![std::path::PathBuf::from(user_dir()), std::path::PathBuf::from("/dev/shm")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().starts_with(user_dir()) && e.file_type().is_ok_and(|t| t.is_dir()) {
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
