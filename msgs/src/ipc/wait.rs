//! How a process sleeps: [`Waiter`], one `ppoll` over its listeners, a [`Doorbell`] and the
//! [`termination_pipe`], with an interval tick.

use super::{drain_events, port_err, IpcError, Listener};
use std::time::{Duration, Instant};

/// The interval every process's [`Waiter`] also wakes on: it checks that the orchestrator
/// lives, heals a listener that missed a wake-up and re-examines every port, so a wake-up
/// that went missing costs at most this long.
pub const AGENT_TICK: Duration = Duration::from_millis(100);

/// The longest an agent's tick grows to while nothing but ticks wakes it (a paused or
/// stalled run): each idle tick doubles the interval up to this, and any notification
/// brings it back to [`AGENT_TICK`]. 164 idle agents ticking every 100 ms cost 14 % of a
/// core; with this backoff 6-8 % (measured). A lost wake-up happens while a process waits for
/// traffic that just started, so its tick is short then.
pub const IDLE_TICK: Duration = Duration::from_secs(1);

/// What ended one wait of a [`Waiter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A notification arrived (and was drained), or a signal other than SIGINT/SIGTERM
    /// interrupted the wait (SIGTSTP, SIGCONT, SIGUSR1, ...: they never end a run).
    Activity,
    /// The interval fired.
    Tick,
    /// SIGINT or SIGTERM: the process should end.
    Terminate,
}

/// Counters of a [`Waiter`], cumulative since it was made.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WaitStats {
    /// Returns from the wait (notifications, signals and ticks).
    pub wakeups: u64,
    /// Of which the interval fired.
    pub ticks: u64,
    /// Lost wake-ups a tick made up for: a tick without any notification on which the
    /// process found work ([`Flow::Progressed`]), and whose notification never came. Until
    /// the next tick the waiter counts the notifications that arrive and the wake-ups by
    /// notification that find work: one notification more than those wake-ups needed was
    /// the one of the tick's work, which the tick only found first (`early_ticks`). It is
    /// counted at that next tick.
    pub healed: u64,
    /// Ticks that found work whose notification was on its way (pending once the work was
    /// done, or arriving later, one more than the work that came after needed): the sender
    /// was between publishing and notifying, so nothing was lost; not in `healed`.
    pub early_ticks: u64,
    /// Listeners a tick found holding notifications although their descriptor was not
    /// readable, drained there: the stuck state of upstream iceoryx2's lost wake-up
    /// (`docs/upstream-iceoryx2-event-race.md`), or a notifier caught between activating its
    /// event and sending its byte. Which one cannot be told from outside iceoryx2; either
    /// way the notifications were made, so that tick counts as their wake-up, and what they
    /// announced is not in `healed`.
    pub drained_on_tick: u64,
    /// Wall-clock time the process spent stopped or starved (SIGSTOP, Ctrl-Z, a machine too
    /// busy to run it): every gap between two returns beyond two ticks. Timeouts subtract
    /// it, so a paused run resumes rather than fails.
    pub paused: Duration,
    /// The tick interval in force: the base tick, or longer while only ticks wake the process
    /// ([`Waiter::with_idle_backoff`]).
    pub interval: Duration,
}

/// How a process sleeps: one `ppoll` over its listeners' descriptors, its doorbell and the
/// termination pipe, with an interval tick. Every process of the run waits only here.
///
/// Not iceoryx2's `WaitSet`: over the one or two listeners a process has, the WaitSet cost a
/// `Vec` allocation and an `fcntl` per fired descriptor on every wake-up (about 3 % of a place
/// agent's time, more of a UAV's), and its signal handling is replaced by [`termination_pipe`].
///
/// Each wake drains the listeners whose descriptor fired (else the next poll would return at
/// once). Each tick also drains every other listener ([`WaitStats::drained_on_tick`]): a
/// listener left holding notifications without a readable descriptor by the upstream race
/// would never wake the process again, so this bounds what any lost wake-up costs to one
/// tick, whatever the iceoryx2 build; the work it held back is found on that tick.
pub struct Waiter {
    listeners: Vec<Listener>,
    /// Rung by other threads of the process (a gateway's Zenoh callbacks).
    doorbell: Option<std::sync::Arc<Doorbell>>,
    tick: Duration,
    /// How far idle ticks may stretch the interval (`tick`: never).
    idle_tick: Duration,
    stats: WaitStats,
    last_return: Instant,
}

/// What the callback of [`Waiter::run`] asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Wait again.
    Continue,
    /// Wait again; this wake-up moved the process on. After a tick that no notification came
    /// with, that is work no event announced (a wake-up lost somewhere): it is counted in
    /// [`WaitStats::healed`], and the tick stays short rather than backing off.
    Progressed,
    Stop,
}

impl Waiter {
    /// A waiter over `listeners`; from now on SIGINT and SIGTERM end its [`Waiter::run`]
    /// (see [`termination_pipe`]) instead of the process.
    pub fn new(listeners: Vec<Listener>, tick: Duration) -> Result<Waiter, IpcError> {
        termination_pipe()?;
        Ok(Waiter { listeners, doorbell: None, tick, idle_tick: tick, stats: WaitStats::default(), last_return: Instant::now() })
    }

    /// Also wake when `bell` is rung (from any thread).
    pub fn with_doorbell(mut self, bell: std::sync::Arc<Doorbell>) -> Waiter {
        self.doorbell = Some(bell);
        self
    }

    /// Let the interval double on every tick that found nothing to do, up to `max`, and fall
    /// back to the base tick on the next notification (agents; see [`IDLE_TICK`]).
    pub fn with_idle_backoff(mut self, max: Duration) -> Waiter {
        self.idle_tick = max.max(self.tick);
        self
    }

    pub fn stats(&self) -> WaitStats {
        self.stats
    }

    /// Call `on_wake` once at once, then after every wake, until it returns
    /// [`Flow::Stop`] or an error, or SIGINT/SIGTERM arrives (then `Ok(Wake::Terminate)`;
    /// otherwise `Ok(Wake::Activity)`).
    pub fn run<E: From<IpcError>>(&mut self, mut on_wake: impl FnMut(Wake, &WaitStats) -> Result<Flow, E>) -> Result<Wake, E> {
        self.run_fired(|wake, stats, _| on_wake(wake, stats))
    }

    /// [`Waiter::run`], telling the callback which listeners (in the order given to
    /// [`Waiter::new`]) held notifications since the last call.
    pub fn run_fired<E: From<IpcError>>(
        &mut self,
        mut on_wake: impl FnMut(Wake, &WaitStats, &[bool]) -> Result<Flow, E>,
    ) -> Result<Wake, E> {
        use iceoryx2::prelude::FileDescriptorBased;
        let pollfd = |fd: i32| libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        // SAFETY: (native_handle) the descriptors belong to listeners and a doorbell this
        // waiter holds for the whole call; poll only reads them.
        let mut fds: Vec<libc::pollfd> = self.listeners.iter().map(|l| pollfd(unsafe { l.file_descriptor().native_handle() })).collect();
        let bell_at = self.doorbell.as_ref().map(|b| {
            fds.push(pollfd(b.raw));
            fds.len() - 1
        });
        let term_at = fds.len();
        fds.push(pollfd(termination_pipe()?));
        let mut fired = vec![false; self.listeners.len()];
        let mut wake = Wake::Activity;
        // The tick comes every `interval` whatever else wakes the process (the orchestrator's
        // supervision and every liveness check depend on it); `interval` grows while the
        // ticks find no notification in between, and shrinks back at the first one.
        let mut interval = self.tick;
        let mut woke_at = Instant::now();
        let mut next_tick = woke_at + interval;
        let mut active = false;
        // the last wake-up was a tick that no notification came with
        let mut bare_tick = false;
        // the last wake-up came with a notification, and how many it drained
        let mut notified = false;
        let mut drained = 0u64;
        // A tick found work whose notification had not come yet (`suspect`). Until the next
        // bare tick this counts the notifications drained and the wake-ups by notification
        // that moved the process on: one notification more than those wake-ups needed was
        // that work's (`early_ticks`); none more, and it never came (`healed`).
        let mut suspect = false;
        let (mut notes, mut moved) = (0u64, 0u64);
        // whether a notification is waiting now
        let pending = |fds: &[libc::pollfd]| {
            let mut probe: Vec<libc::pollfd> = fds.iter().map(|p| pollfd(p.fd)).collect();
            // SAFETY: valid pollfds of descriptors this waiter holds; timeout 0.
            unsafe { libc::poll(probe.as_mut_ptr(), probe.len() as libc::nfds_t, 0) > 0 }
        };
        loop {
            let flow = on_wake(wake, &self.stats, &fired)?;
            if suspect && notified {
                notes += drained;
                moved += u64::from(flow == Flow::Progressed);
            }
            match flow {
                Flow::Stop => {
                    if suspect {
                        self.resolve(notes, moved);
                    }
                    return Ok(Wake::Activity);
                }
                Flow::Progressed if bare_tick => {
                    // Work on a tick that no notification came with. If a notification is
                    // pending now, the tick only came first (the sender notifies right after
                    // it publishes). Otherwise the wake-ups until the next tick tell. Either way the tick
                    // stays short while it is what moves this process on.
                    if pending(&fds[..self.listeners.len()]) {
                        self.stats.early_ticks += 1;
                    } else {
                        if suspect {
                            // a second tick with unannounced work before the first was told
                            self.resolve(notes, moved);
                        }
                        (suspect, notes, moved) = (true, 0, 0);
                        active = true;
                        interval = self.tick;
                        next_tick = next_tick.min(Instant::now() + interval);
                    }
                }
                Flow::Progressed | Flow::Continue => {}
            }
            fired.iter_mut().for_each(|f| *f = false);
            // from the time the last wait returned, not read again: one clock read per
            // wake-up (the callback's own time makes the tick at most that much late)
            let timeout = next_tick.saturating_duration_since(woke_at);
            let ts = libc::timespec { tv_sec: timeout.as_secs() as libc::time_t, tv_nsec: timeout.subsec_nanos() as libc::c_long };
            fds.iter_mut().for_each(|p| p.revents = 0);
            // SAFETY: `fds` is a valid array of pollfds for its length; no signal mask is
            // changed (null), so this is poll with a nanosecond timeout.
            let r = unsafe { libc::ppoll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, &ts, std::ptr::null()) };
            // EINTR: some signal. SIGINT/SIGTERM show in the termination pipe; any other
            // signal (SIGTSTP, SIGCONT, ...) must not end the run.
            let interrupted = r < 0;
            if interrupted {
                let e = std::io::Error::last_os_error();
                if e.raw_os_error() != Some(libc::EINTR) {
                    return Err(port_err("waiter", "ppoll", e).into());
                }
            }
            if let Some(bad) = fds.iter().find(|p| p.revents & libc::POLLNVAL != 0) {
                return Err(port_err("waiter", "ppoll", format!("descriptor {} is not open", bad.fd)).into());
            }
            let ready = |i: usize| !interrupted && fds[i].revents != 0;
            if ready(term_at) {
                return Ok(Wake::Terminate);
            }
            let now = Instant::now();
            woke_at = now;
            let gap = now.duration_since(self.last_return);
            if gap > 2 * interval {
                self.stats.paused += gap - 2 * interval;
            }
            let bell_rang = bell_at.is_some_and(ready);
            if let (true, Some(b)) = (bell_rang, &self.doorbell) {
                b.drain();
            }
            for (i, f) in fired.iter_mut().enumerate() {
                *f = ready(i);
            }
            let ticked = now >= next_tick;
            drained = 0;
            for (l, f) in self.listeners.iter().zip(fired.iter_mut()) {
                if *f {
                    drained += drain_events(l);
                } else if ticked {
                    // The tick may have come a moment before a notification's byte (the
                    // descriptor readable by now), or find a listener stuck (see
                    // `drain_on_tick`). Either way notifications were made (their events are
                    // there), so what they announce is no unannounced work: this wake-up
                    // counts as theirs.
                    let (n, stuck) = drain_on_tick(l);
                    if n > 0 {
                        drained += n;
                        *f = true;
                    }
                    if stuck {
                        self.stats.drained_on_tick += 1;
                        tracing::debug!(
                            drained = self.stats.drained_on_tick,
                            "a tick drained a listener whose descriptor did not show its notifications"
                        );
                    }
                }
            }
            notified = fired.contains(&true) || bell_rang;
            if notified {
                active = true;
                if interval > self.tick {
                    interval = self.tick;
                    next_tick = next_tick.min(now + interval);
                }
            }
            bare_tick = ticked && !notified;
            if bare_tick && suspect {
                // a whole tick: whatever notification that work had has come by now
                suspect = false;
                self.resolve(notes, moved);
            }
            if ticked {
                interval = if active { self.tick } else { (interval * 2).min(self.idle_tick) };
                next_tick = now + interval;
                active = false;
                self.stats.ticks += 1;
            }
            self.last_return = now;
            self.stats.wakeups += 1;
            self.stats.interval = interval;
            wake = if ticked { Wake::Tick } else { Wake::Activity };
        }
    }

    /// A tick found unannounced work; since then `notes` notifications came, on wake-ups of
    /// which `moved` found work.
    fn resolve(&mut self, notes: u64, moved: u64) {
        if notes > moved {
            self.stats.early_ticks += 1;
        } else {
            self.stats.healed += 1;
            tracing::debug!(healed = self.stats.healed, notes, moved, "healed: a tick found work whose notification never came");
        }
    }
}

/// The read end of the process's termination pipe, made on first use (every process's
/// `process_setup` does): from then on [`TERMINATION_SIGNALS`] no longer end the process at
/// once but set [`termination_requested`] and write a byte into the pipe, which every
/// [`Waiter`] polls and which is never drained, so the request stays visible to each later
/// wait. The write is all the handler does (async-signal-safe), and a signal that arrives
/// between two polls is seen by the next one: none is lost, whichever thread takes it.
pub fn termination_pipe() -> Result<i32, IpcError> {
    static PIPE: std::sync::OnceLock<Result<i32, String>> = std::sync::OnceLock::new();
    static WRITE_END: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(-1);
    extern "C" fn on_termination(_: libc::c_int) {
        TERMINATED.store(true, std::sync::atomic::Ordering::Relaxed);
        let fd = WRITE_END.load(std::sync::atomic::Ordering::Relaxed);
        if fd >= 0 {
            let byte = 1u8;
            // SAFETY: write(2) is async-signal-safe; one byte from a valid local. A full
            // pipe (EAGAIN) means the request is already visible.
            unsafe { libc::write(fd, (&byte as *const u8).cast(), 1) };
        }
    }
    let made = PIPE.get_or_init(|| {
        let mut ends = [0i32; 2];
        // SAFETY: pipe2 writes two descriptors into a valid array of two.
        if unsafe { libc::pipe2(ends.as_mut_ptr(), libc::O_NONBLOCK | libc::O_CLOEXEC) } != 0 {
            return Err(std::io::Error::last_os_error().to_string());
        }
        WRITE_END.store(ends[1], std::sync::atomic::Ordering::Relaxed);
        for sig in TERMINATION_SIGNALS {
            // SAFETY: a zeroed sigaction with a handler that only calls write(2); no
            // SA_RESTART, so a blocking call in progress returns EINTR.
            unsafe {
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_termination as extern "C" fn(libc::c_int) as libc::sighandler_t;
                libc::sigemptyset(&mut sa.sa_mask);
                if libc::sigaction(sig, &sa, std::ptr::null_mut()) != 0 {
                    return Err(std::io::Error::last_os_error().to_string());
                }
            }
        }
        Ok(ends[0])
    });
    made.clone().map_err(|detail| IpcError::Port { what: "waiter", name: "termination pipe".into(), detail })
}

/// The signals that stop a run cleanly: SIGINT and SIGTERM, SIGHUP (a closed terminal) and
/// the signals whose default action would end the process at once, torn files and all
/// (SIGALRM, SIGXCPU, SIGVTALRM, SIGPROF).
pub const TERMINATION_SIGNALS: [libc::c_int; 7] =
    [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGALRM, libc::SIGXCPU, libc::SIGVTALRM, libc::SIGPROF];

static TERMINATED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether one of [`TERMINATION_SIGNALS`] has arrived since [`termination_pipe`] installed
/// the handlers: what a loop that does not wait on a [`Waiter`] (the in-process run) checks.
pub fn termination_requested() -> bool {
    TERMINATED.load(std::sync::atomic::Ordering::Relaxed)
}

/// Drain a listener that did not fire on a tick: how many notifications it held, and whether
/// it held them although its descriptor was not readable, and still is not a moment later
/// (the stuck state of the upstream race, or a notifier caught between activating its event
/// and sending its byte for longer than the pause: preempted). A byte that arrives after the
/// drain only wakes the process once more, to find nothing.
fn drain_on_tick(l: &Listener) -> (u64, bool) {
    use iceoryx2::prelude::FileDescriptorBased;
    // SAFETY: the descriptor belongs to `l`, which outlives this call; poll only reads it.
    let fd = unsafe { l.file_descriptor().native_handle() };
    let readable = || {
        let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd, timeout 0 (never blocks).
        unsafe { libc::poll(&mut p, 1, 0) > 0 && p.revents & libc::POLLIN != 0 }
    };
    let was_readable = readable();
    let n = drain_events(l);
    if was_readable || n == 0 {
        return (n, false);
    }
    std::thread::sleep(Duration::from_micros(200));
    (n, !readable())
}

/// A wake-up another thread of the process can ring (an `eventfd`), waited on by a
/// [`Waiter`] beside its listeners: a gateway's Zenoh callbacks hand over what arrived and
/// ring it. Ringing is one `write`, safe from any thread.
pub struct Doorbell {
    /// Owns the descriptor: it is closed when the bell is dropped.
    _fd: iceoryx2::prelude::FileDescriptor,
    raw: i32,
}

impl std::fmt::Debug for Doorbell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Doorbell({})", self.raw)
    }
}

impl Doorbell {
    pub fn new() -> Result<Doorbell, IpcError> {
        // SAFETY: eventfd has no memory-safety preconditions; the descriptor is owned below.
        let raw = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
        let fd =
            iceoryx2::prelude::FileDescriptor::new(raw).ok_or_else(|| port_err("doorbell", "eventfd", std::io::Error::last_os_error()))?;
        Ok(Doorbell { _fd: fd, raw })
    }

    pub fn ring(&self) {
        let one: u64 = 1;
        // SAFETY: writes 8 bytes from a valid u64 to a descriptor this value owns.
        unsafe {
            libc::write(self.raw, (&one as *const u64).cast(), 8);
        }
    }

    fn drain(&self) {
        let mut v: u64 = 0;
        // SAFETY: reads 8 bytes into a valid u64 from a non-blocking descriptor we own.
        unsafe {
            libc::read(self.raw, (&mut v as *mut u64).cast(), 8);
        }
    }
}
