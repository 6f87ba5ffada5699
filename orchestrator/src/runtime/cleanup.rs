//! Rounds of a job the supervisor must not wait on for ever: iceoryx2's dead-node cleanup.
//! It can hang inside iceoryx2 (the zero-sized segment of a process killed while it created a
//! connection, docs/upstream-iceoryx2-zero-size-open.md, patched in vendor/), and with forty dead UAVs on a loaded machine
//! one round takes longer than the supervisor can stand still (seconds; it is milliseconds
//! otherwise). So it runs on a thread of its own, one round at a time:
//!
//! - [`Rounds::want`] asks for a round that starts after the call (what a process that died
//!   just now left is then seen by it) and names that round: the one it starts, or the one
//!   after the round still running (started as soon as that one is done);
//! - [`Rounds::wait`] waits for a round a bounded time, [`Rounds::poll`] not at all;
//! - [`Rounds::done`] says whether a round has come back.
//!
//! A round that never returns blocks the later ones (they would most likely hang on the same
//! file): a hang costs one thread, not one thread a death.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, TryRecvError};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How a round ended.
#[derive(Debug, PartialEq, Eq, Clone, Copy)]
pub enum Ended<T> {
    /// It returned this.
    Returned(T),
    /// It panicked.
    Panicked,
}

/// Runs `job` in rounds, one at a time, each on a thread of its own.
pub struct Rounds<T> {
    job: Arc<dyn Fn() -> T + Send + Sync>,
    /// The round running now, where its result comes, and when it started.
    running: Option<(u64, Receiver<T>, Instant)>,
    /// The last round started (0: none yet).
    started: u64,
    /// The last round that came back (rounds come back in order).
    finished: u64,
    /// How the rounds that came back since the last [`Rounds::take_ended`] ended, and how
    /// long each ran.
    ended: Vec<(Ended<T>, Duration)>,
    /// A round was asked for while one was running: it starts when that one is done.
    wanted: bool,
}

impl<T: Send + 'static> Rounds<T> {
    pub fn new(job: impl Fn() -> T + Send + Sync + 'static) -> Self {
        Self { job: Arc::new(job), running: None, started: 0, finished: 0, ended: Vec::new(), wanted: false }
    }

    /// Ask for a round that starts after now; the round that will be it.
    pub fn want(&mut self) -> u64 {
        // a round that came back is taken in first, so that the round this call starts (or the
        // one asked for before, started now) counts: it starts after the call
        self.take_in();
        match self.running {
            Some((r, ..)) => {
                self.wanted = true;
                r + 1
            }
            None => self.start(),
        }
    }

    /// Whether round `round` (and so every round before it) has come back.
    pub fn done(&self, round: u64) -> bool {
        self.finished >= round
    }

    /// Take in a round that came back, if one did, and start the one asked for meanwhile.
    pub fn poll(&mut self) {
        self.take_in();
        self.start_wanted();
    }

    /// Take in the running round if it came back (nothing is started).
    fn take_in(&mut self) {
        let Some((r, rx, _)) = &self.running else { return };
        let ended = match rx.try_recv() {
            Ok(v) => Ended::Returned(v),
            Err(TryRecvError::Disconnected) => Ended::Panicked,
            Err(TryRecvError::Empty) => return,
        };
        let r = *r;
        self.finish(r, ended);
    }

    fn start_wanted(&mut self) {
        if self.wanted && self.running.is_none() {
            self.start();
        }
    }

    /// Wait until round `round` has come back, `limit` at most; whether it has.
    pub fn wait(&mut self, round: u64, limit: Duration) -> bool {
        let deadline = Instant::now() + limit;
        self.poll();
        while !self.done(round) {
            let Some((r, rx, _)) = &self.running else { return false };
            let r = *r;
            let ended = match rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(v) => Ended::Returned(v),
                Err(RecvTimeoutError::Disconnected) => Ended::Panicked,
                Err(RecvTimeoutError::Timeout) => return false,
            };
            self.finish(r, ended);
            self.start_wanted();
        }
        true
    }

    /// How the rounds that came back since the last call ended, and how long each ran, in
    /// order.
    pub fn take_ended(&mut self) -> Vec<(Ended<T>, Duration)> {
        std::mem::take(&mut self.ended)
    }

    fn start(&mut self) -> u64 {
        let (tx, rx) = mpsc::channel();
        let job = self.job.clone();
        std::thread::spawn(move || {
            let _ = tx.send(job());
        });
        self.started += 1;
        self.running = Some((self.started, rx, Instant::now()));
        self.wanted = false;
        self.started
    }

    fn finish(&mut self, r: u64, ended: Ended<T>) {
        self.finished = r;
        if let Some((.., since)) = self.running.take() {
            self.ended.push((ended, since.elapsed()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;

    const SHORT: Duration = Duration::from_millis(50);
    const LONG: Duration = Duration::from_secs(10);

    fn ended<T: Send + 'static>(r: &mut Rounds<T>) -> Vec<Ended<T>> {
        r.take_ended().into_iter().map(|(e, _)| e).collect()
    }

    /// A job whose rounds each wait for a release, counting the rounds started.
    fn gated() -> (Rounds<usize>, Arc<AtomicUsize>, mpsc::Sender<()>) {
        let started = Arc::new(AtomicUsize::new(0));
        let (release, gate) = mpsc::channel::<()>();
        let gate = Mutex::new(gate);
        let s = started.clone();
        let rounds = Rounds::new(move || {
            let n = s.fetch_add(1, Ordering::SeqCst) + 1;
            gate.lock().unwrap().recv().ok();
            n
        });
        (rounds, started, release)
    }

    /// The round `second` starts by itself (no further ask) within `LONG` of `t`; once
    /// released, it comes back.
    fn second_round_starts_and_returns(r: &mut Rounds<usize>, second: u64, started: &AtomicUsize, release: &mpsc::Sender<()>, t: Instant) {
        while started.load(Ordering::SeqCst) < 2 {
            assert!(t.elapsed() < LONG, "the round asked for did not start");
            std::thread::sleep(Duration::from_millis(1));
        }
        release.send(()).unwrap();
        assert!(r.wait(second, LONG));
    }

    #[test]
    fn a_round_that_returns_in_time_is_done_with_its_value() {
        let mut r = Rounds::new(|| 7);
        let a = r.want();
        assert!(r.wait(a, LONG));
        let b = r.want();
        assert!(b > a && r.wait(b, LONG));
        assert_eq!(ended(&mut r), vec![Ended::Returned(7), Ended::Returned(7)]);
        assert!(r.take_ended().is_empty());
    }

    #[test]
    fn a_death_while_a_round_runs_waits_for_the_next_round_not_this_one() {
        let (mut r, started, release) = gated();
        let first = r.want();
        assert!(!r.wait(first, SHORT), "the gated round came back by itself");
        // asked for while the first runs: covered by the round after it, which starts only
        // once the first is done
        let second = r.want();
        assert_eq!(second, first + 1);
        assert_eq!(r.want(), second, "two asks while one round runs need one more round, not two");
        assert_eq!(started.load(Ordering::SeqCst), 1, "a second round started beside the running one");
        release.send(()).unwrap();
        assert!(r.wait(first, LONG));
        assert!(!r.done(second), "the first round's end was taken for the second's");
        release.send(()).unwrap();
        assert!(r.wait(second, LONG));
        assert_eq!(started.load(Ordering::SeqCst), 2);
        assert_eq!(ended(&mut r), vec![Ended::Returned(1), Ended::Returned(2)]);
    }

    #[test]
    fn polling_takes_in_a_late_round_and_starts_the_one_asked_for() {
        let (mut r, started, release) = gated();
        let first = r.want();
        let second = r.want();
        release.send(()).unwrap();
        let t = Instant::now();
        while !r.done(first) {
            assert!(t.elapsed() < LONG, "a released round never came back");
            r.poll();
            std::thread::sleep(Duration::from_millis(1));
        }
        // the second round started on its own, without another ask
        second_round_starts_and_returns(&mut r, second, &started, &release, t);
    }

    #[test]
    fn a_death_just_after_a_round_came_back_needs_the_round_it_starts_not_one_more() {
        let (mut r, started, release) = gated();
        let first = r.want();
        let second = r.want();
        release.send(()).unwrap();
        // round one comes back unseen; the next ask takes it in and starts the round asked for
        // before, which begins after this ask and so covers it
        while Arc::strong_count(&r.job) > 1 {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(r.want(), second, "asked for one round more than needed");
        assert!(r.done(first));
        let t = Instant::now();
        second_round_starts_and_returns(&mut r, second, &started, &release, t);
    }

    #[test]
    fn a_round_that_never_returns_blocks_later_ones_and_costs_one_thread() {
        let (mut r, started, _release) = gated();
        let first = r.want();
        for _ in 0..5 {
            assert_eq!(r.want(), first + 1);
            assert!(!r.wait(first + 1, Duration::from_millis(5)));
        }
        assert_eq!(started.load(Ordering::SeqCst), 1);
    }

    #[test]
    fn a_round_that_panics_is_done_and_says_so() {
        let calls = Arc::new(AtomicUsize::new(0));
        let c = calls.clone();
        let mut r = Rounds::new(move || {
            if c.fetch_add(1, Ordering::SeqCst) == 0 {
                panic!("cleanup failed");
            }
            4
        });
        let a = r.want();
        assert!(r.wait(a, LONG));
        let b = r.want();
        assert!(r.wait(b, LONG));
        assert_eq!(ended(&mut r), vec![Ended::Panicked, Ended::Returned(4)]);
    }
}
