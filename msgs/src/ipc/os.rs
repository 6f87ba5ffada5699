//! The process and the OS: scheduling policy, signals, and whether other processes live.

use super::IpcError;

/// Put the calling thread under `policy` (`SCHED_FIFO` at priority 1). Every agent sets it
/// for itself from its [`crate::RunConfig`] once it has said it is ready, so that agents a
/// launch script starts get it too, and start-up (creating and opening services, with
/// iceoryx2's short spins on other processes) runs under the policy the agent was started
/// with. Real time is set with `SCHED_RESET_ON_FORK`: the children of a real-time process
/// start unprivileged (the orchestrator's replacements) and raise themselves when ready.
pub fn set_sched(policy: crate::Sched) -> Result<(), IpcError> {
    let (p, prio) = match policy {
        crate::Sched::Other => (libc::SCHED_OTHER, 0),
        crate::Sched::Batch => (libc::SCHED_BATCH, 0),
        crate::Sched::Fifo => (libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, 1),
    };
    let param = libc::sched_param { sched_priority: prio };
    // A policy already in force is not set again (`--sched other` needs no system call).
    // SAFETY: pid 0 is the calling thread; the query takes no pointer.
    let in_force = unsafe { libc::sched_getscheduler(0) } == p && policy != crate::Sched::Fifo;
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param for the call.
    if in_force || unsafe { libc::sched_setscheduler(0, p, &param) } == 0 {
        return Ok(());
    }
    let e = std::io::Error::last_os_error();
    let hint = match (policy, e.raw_os_error()) {
        (crate::Sched::Fifo, Some(libc::EPERM)) => " (real-time needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least 1, see `ulimit -r`)",
        _ => "",
    };
    Err(IpcError::Sched { policy: policy.name(), why: e.to_string(), hint })
}

/// Lower the calling thread's nice value to `nice` (a higher share of the CPU against the
/// run's agents), if this process may (`CAP_SYS_NICE`); whether it did. Linux keeps a nice
/// value per thread.
pub fn raise_this_thread(nice: i32) -> bool {
    // SAFETY: gettid has no preconditions; setpriority with PRIO_PROCESS and a thread id
    // changes that thread's nice value only.
    unsafe {
        let tid = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, nice) == 0
    }
}

/// Whether this process may put itself under `policy` (asked on a short-lived thread of its
/// own, since the policy is per thread: nothing of the caller changes).
pub fn may_use(policy: crate::Sched) -> bool {
    std::thread::spawn(move || {
        let ok = set_sched(policy).is_ok();
        let _ = set_sched(crate::Sched::Other);
        ok
    })
    .join()
    .unwrap_or(false)
}

/// The scheduling policy process `pid` runs under, from `/proc/PID/stat` (field 41).
pub fn sched_of(pid: u32) -> Option<crate::Sched> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // fields after the command (which may hold spaces) start at field 3
    let rest = s.rsplit_once(") ")?.1;
    crate::Sched::from_linux(rest.split_whitespace().nth(41 - 3)?.parse().ok()?)
}

/// Take an exclusive advisory lock (`flock`) on `file` without waiting; whether it was
/// taken. The kernel releases it when the descriptor is closed, also by the holder's death.
pub(super) fn try_lock_exclusive(file: &std::fs::File) -> bool {
    use std::os::fd::AsRawFd;
    // SAFETY: flock on a descriptor `file` owns, open for the whole call.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 }
}

/// Take a shared advisory lock (`flock`) on `file` without waiting; whether it was taken.
pub(super) fn try_lock_shared(file: &std::fs::File) -> bool {
    use std::os::fd::AsRawFd;
    // SAFETY: flock on a descriptor `file` owns, open for the whole call.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_SH | libc::LOCK_NB) == 0 }
}

/// Let go of this descriptor's advisory lock on `file`.
pub(super) fn unlock(file: &std::fs::File) {
    use std::os::fd::AsRawFd;
    // SAFETY: flock on a descriptor `file` owns, open for the whole call.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_UN) };
}

/// What every process of a run does first: [`ignore_stray_signals`], the termination
/// handlers ([`super::termination_pipe`]: SIGINT, SIGTERM, SIGHUP and the timer signals stop
/// it cleanly, also when it was started with them ignored), then tracing to stderr filtered
/// by `RUST_LOG` (default: warnings, and iceoryx2's own log only for errors), in colour only
/// on a terminal; then the executable's code in 2 MiB pages where the kernel allows
/// ([`super::huge_code`]).
pub fn process_setup() {
    use std::io::IsTerminal;
    ignore_stray_signals();
    if let Err(e) = super::termination_pipe() {
        eprintln!("warning: {e}: SIGINT and SIGTERM end this process at once");
    }
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn,iceoryx2_bb_loggers=error".into()))
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .init();
    let code = super::huge_code();
    tracing::debug!(%code, "code pages");
}

/// The signals that stop a run (see [`super::termination_pipe`]) are handled; of the others
/// whose default action would terminate a process, nobody means SIGUSR1 or SIGUSR2 as "stop
/// the run": they are ignored. Stop and continue (Ctrl-Z, `fg`) and SIGURG keep their
/// defaults, which pause or do nothing. SIGPIPE is ignored too, whatever the runtime did: a
/// notification to a listener whose process died is a write to a FIFO without a reader (the
/// vendored iceoryx2-cal's trigger), which must fail with `EPIPE`, not kill the notifier.
/// Call it first thing in `main`; agents inherit it across `exec`.
pub fn ignore_stray_signals() {
    for sig in [libc::SIGUSR1, libc::SIGUSR2, libc::SIGPIPE] {
        // SAFETY: setting a signal's disposition to SIG_IGN has no memory-safety preconditions.
        unsafe {
            libc::signal(sig, libc::SIG_IGN);
        }
    }
}

/// End this process with SIGKILL, as a crash would (planned failures).
pub fn kill_self() -> ! {
    // SAFETY: sending a signal to ourselves has no memory-safety preconditions.
    unsafe {
        libc::kill(libc::getpid(), libc::SIGKILL);
    }
    std::process::abort()
}

/// Ask process `pid` to stop (SIGTERM), as Ctrl-C would: a run ends cleanly between two
/// steps. An error names why not (no such process, another user's).
pub fn terminate(pid: u32) -> std::io::Result<()> {
    // pid 0 and what would be negative (a process group) are no process
    if pid == 0 || pid > i32::MAX as u32 {
        return Err(std::io::Error::from(std::io::ErrorKind::InvalidInput));
    }
    // SAFETY: kill has no memory preconditions.
    if unsafe { libc::kill(pid as i32, libc::SIGTERM) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// The CPU time (seconds) process `pid` has used so far: the time its threads ran, in
/// nanoseconds, from each one's `/proc/PID/task/TID/schedstat`, or else user and system
/// time from `/proc/PID/stat` in the kernel's clock ticks (10 ms, too coarse for a process
/// that ran a few milliseconds). The precise figure leaves out threads that have ended (the
/// agents' only threads end with them). `None` if neither can be read (gone, or another
/// user's).
pub fn cpu_of(pid: u32) -> Option<f64> {
    let ran = |task: std::fs::DirEntry| -> Option<u64> {
        std::fs::read_to_string(task.path().join("schedstat")).ok()?.split_whitespace().next()?.parse().ok()
    };
    if let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) {
        let ns: Option<u64> = tasks.map(|t| ran(t.ok()?)).sum();
        if let Some(ns) = ns {
            return Some(ns as f64 * 1e-9);
        }
    }
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    cpu_from_stat(&s)
}

/// utime + stime of a `/proc/PID/stat` line, in seconds: the 14th and 15th fields, counted
/// after the command name (which may hold spaces and parentheses: it ends at the last `)`).
fn cpu_from_stat(stat: &str) -> Option<f64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace().skip(11);
    let (utime, stime): (u64, u64) = (fields.next()?.parse().ok()?, fields.next()?.parse().ok()?);
    // SAFETY: sysconf has no preconditions.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    (ticks > 0).then(|| (utime + stime) as f64 / ticks as f64)
}

/// The machine's CPU time so far, all CPUs together, in clock ticks: all of it and the part
/// the hypervisor gave to others while this guest wanted it ("steal", `/proc/stat`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MachineCpu {
    pub total: u64,
    pub steal: u64,
}

impl MachineCpu {
    /// Now, from `/proc/stat`; `None` if it cannot be read.
    pub fn now() -> Option<MachineCpu> {
        Self::parse(&std::fs::read_to_string("/proc/stat").ok()?)
    }

    /// The `cpu` line of a `/proc/stat` text: user, nice, system, idle, iowait, irq, softirq,
    /// steal, ... (guest time is counted in user already).
    fn parse(stat: &str) -> Option<MachineCpu> {
        let line = stat.lines().find(|l| l.starts_with("cpu "))?;
        let v: Vec<u64> = line.split_whitespace().skip(1).take(8).map(|x| x.parse().ok()).collect::<Option<_>>()?;
        (v.len() == 8).then(|| MachineCpu { total: v.iter().sum(), steal: v[7] })
    }

    /// The share of the CPU time between `earlier` and this that was stolen, 0 to 1.
    pub fn steal_since(&self, earlier: &MachineCpu) -> Option<f64> {
        let total = self.total.checked_sub(earlier.total)?;
        (total > 0).then(|| self.steal.saturating_sub(earlier.steal) as f64 / total as f64)
    }
}

/// The CPU time (user and system, seconds) this process has used so far, all its threads.
pub fn cpu_of_self() -> f64 {
    // SAFETY: a zeroed rusage is a valid out-parameter.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: RUSAGE_SELF and a valid pointer.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(ru.ru_utime) + t(ru.ru_stime)
}

/// The file name of the executable of process `pid` (`/proc/PID/exe`), if it can be read.
pub fn exe_name(pid: u32) -> Option<String> {
    let p = std::fs::read_link(format!("/proc/{pid}/exe")).ok()?;
    Some(p.file_name()?.to_string_lossy().trim_end_matches(" (deleted)").to_string())
}

/// Whether process `pid` is alive: it exists (signal 0 probes without sending anything)
/// and is not a zombie. A killed process its parent has not reaped yet still answers
/// signal 0; its agents must see it as gone, or they outlive it for as long as its parent
/// waits, holding the pipes they inherited from it.
pub fn process_alive(pid: u32) -> bool {
    // SAFETY: kill with signal 0 only checks for existence and permission.
    if unsafe { libc::kill(pid as i32, 0) } != 0 {
        return false;
    }
    // the state follows the command name, which may itself hold ") "
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| s.rsplit_once(") ").is_some_and(|(_, rest)| !rest.starts_with(['Z', 'X'])))
        .unwrap_or(false)
}

/// A watch on one other process (an agent's orchestrator): a pidfd, which turns readable
/// once the process has exited, reaped or not. Asking it is one `poll` with no timeout,
/// where [`process_alive`] opens and parses `/proc/<pid>/stat` (that was about 1 % of a
/// swarm-200 run's CPU at 8x8, on every agent's tick); and it cannot be fooled by the pid
/// being reused. Where pidfds are not available it falls back to [`process_alive`].
pub struct ProcessWatch {
    pid: u32,
    fd: Option<std::os::fd::OwnedFd>,
}

impl ProcessWatch {
    /// Watch `pid`, which should be alive now (a pid that is already gone is reported gone).
    pub fn new(pid: u32) -> ProcessWatch {
        // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
        let raw = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
        let fd = (raw >= 0).then(|| {
            use std::os::fd::FromRawFd;
            // SAFETY: the descriptor was just returned to us and nothing else owns it.
            unsafe { std::os::fd::OwnedFd::from_raw_fd(raw as i32) }
        });
        ProcessWatch { pid, fd }
    }

    /// Whether the process still runs (not exited, not a zombie).
    pub fn alive(&self) -> bool {
        use std::os::fd::AsRawFd;
        let Some(fd) = &self.fd else { return process_alive(self.pid) };
        let mut p = libc::pollfd { fd: fd.as_raw_fd(), events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd, no timeout.
        let n = unsafe { libc::poll(&mut p, 1, 0) };
        match n {
            0 => true,
            1.. => false,
            // EINTR and the like: ask the slow way rather than guess
            _ => process_alive(self.pid),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn the_stolen_share_is_the_steal_column_over_all_the_time_that_passed() {
        let a = MachineCpu::parse("cpu  100 0 50 800 0 0 0 50 0 0\ncpu0 1 2 3 4 5 6 7 8 9 10\n").unwrap();
        assert_eq!(a, MachineCpu { total: 1000, steal: 50 });
        let b = MachineCpu::parse("cpu  200 0 100 900 0 0 0 300 0 0\n").unwrap();
        // 500 ticks passed, 250 of them stolen
        assert_eq!(b.steal_since(&a), Some(0.5));
        assert_eq!(a.steal_since(&a), None, "no time passed");
        assert_eq!(MachineCpu::parse("cpu 1 2 3\n"), None, "a line without the steal column");
        assert!(MachineCpu::now().is_some(), "this machine's /proc/stat");
    }

    #[test]
    fn the_cpu_of_a_stat_line_is_its_utime_and_stime_after_the_command_name() {
        // SAFETY: sysconf has no preconditions.
        let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
        // a command name with a space and a parenthesis, utime 250 and stime 50 ticks
        let line = "4242 (a (b) c) S 1 4242 4242 0 -1 4194560 100 0 0 0 250 50 0 0 20 0 1 0 77 1000 10";
        assert_eq!(cpu_from_stat(line), Some(300.0 / hz));
        assert_eq!(cpu_from_stat("4242 (cut) S 1 2"), None, "a line without the fields");
        assert_eq!(cpu_from_stat("no parenthesis"), None);
        // this process has used some CPU, and reads the same through both
        let mine = cpu_of(std::process::id()).expect("this process's stat");
        assert!(mine >= 0.0 && mine <= cpu_of_self() + 0.05, "{mine} against {}", cpu_of_self());
    }

    #[test]
    fn a_killed_child_is_not_alive_before_it_is_reaped() {
        let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
        let pid = child.id();
        assert!(process_alive(pid), "a sleeping child is alive");
        child.kill().unwrap();
        // a zombie until reaped: signal 0 still reaches it
        let t = std::time::Instant::now();
        while std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| !s.contains(") Z")) && t.elapsed() < Duration::from_secs(5)
        {
            std::thread::sleep(Duration::from_millis(5));
        }
        // SAFETY: signal 0 to our own unreaped child.
        assert_eq!(unsafe { libc::kill(pid as i32, 0) }, 0, "the zombie still answers signal 0");
        assert!(!process_alive(pid), "a zombie is not alive");
        child.wait().unwrap();
        assert!(!process_alive(pid), "a reaped child is not alive");
    }

    #[test]
    fn a_watched_process_is_gone_once_killed_also_before_it_is_reaped() {
        let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
        let w = ProcessWatch::new(child.id());
        assert!(w.fd.is_some(), "pidfd_open is available on this kernel");
        assert!(w.alive(), "a sleeping child is alive");
        child.kill().unwrap();
        let t = std::time::Instant::now();
        while w.alive() && t.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(5));
        }
        // SAFETY: signal 0 to our own unreaped child.
        assert_eq!(unsafe { libc::kill(child.id() as i32, 0) }, 0, "not reaped yet: a zombie still answers signal 0");
        assert!(!w.alive(), "a killed child is gone to its watch before it is reaped");
        child.wait().unwrap();
        assert!(!w.alive(), "and after");
        // the fallback agrees
        let fallback = ProcessWatch { pid: child.id(), fd: None };
        assert!(!fallback.alive());
        assert!(ProcessWatch { pid: std::process::id(), fd: None }.alive());
    }

    #[test]
    fn a_policy_set_is_the_policy_in_force_and_proc_reads_it() {
        // a thread of its own: the policy is per thread, and the test harness shares threads
        std::thread::spawn(|| {
            set_sched(crate::Sched::Batch).expect("SCHED_BATCH needs no privilege");
            // SAFETY: querying the calling thread's policy.
            assert_eq!(unsafe { libc::sched_getscheduler(0) }, libc::SCHED_BATCH);
            // a child started now inherits it, and /proc shows it
            let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
            assert_eq!(sched_of(child.id()), Some(crate::Sched::Batch));
            let _ = child.kill();
            let _ = child.wait();
            set_sched(crate::Sched::Other).unwrap();
            // SAFETY: querying the calling thread's policy.
            assert_eq!(unsafe { libc::sched_getscheduler(0) }, libc::SCHED_OTHER);
        })
        .join()
        .unwrap();
        // real time is not inherited: a child of a real-time thread starts under the default
        if may_use(crate::Sched::Fifo) {
            std::thread::spawn(|| {
                set_sched(crate::Sched::Fifo).unwrap();
                // SAFETY: querying the calling thread's policy.
                assert_eq!(unsafe { libc::sched_getscheduler(0) } & !libc::SCHED_RESET_ON_FORK, libc::SCHED_FIFO);
                let mut child = std::process::Command::new("sleep").arg("5").spawn().expect("sleep");
                let policy = sched_of(child.id());
                let _ = child.kill();
                let _ = child.wait();
                set_sched(crate::Sched::Other).unwrap();
                assert_eq!(policy, Some(crate::Sched::Other));
            })
            .join()
            .unwrap();
        }
        assert_eq!(sched_of(u32::MAX), None);
        assert_eq!(crate::Sched::from_linux(2), None, "round-robin is none of ours");
    }
}
