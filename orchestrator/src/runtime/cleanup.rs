//! A job the supervisor must not wait on for ever: iceoryx2's dead-node cleanup, which once
//! hung on the zero-sized segment of a process killed while it created a connection
//! (docs/upstream-iceoryx2-zero-size-open.md). It runs on a thread of its own and is waited
//! for a bounded time. One that did not return is kept: while it still runs no second one
//! starts (it would most likely hang on the same file), so a hang costs one thread, not one
//! thread a death.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, TryRecvError};
use std::time::Duration;

/// What [`Bounded::run`] came to.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome<T> {
    /// The job returned within the limit.
    Done(T),
    /// The job did not return within the limit; it goes on alone.
    TimedOut,
    /// An earlier job is still running, so this one was not started.
    Busy,
    /// The job panicked.
    Failed,
}

/// Runs one job at a time on a thread of its own and waits for it a bounded time.
pub struct Bounded<T> {
    limit: Duration,
    running: Option<Receiver<T>>,
}

impl<T: Send + 'static> Bounded<T> {
    pub fn new(limit: Duration) -> Self {
        Self { limit, running: None }
    }

    /// Start `job` unless an earlier one is still running, and wait for it `limit` at most.
    pub fn run(&mut self, job: impl FnOnce() -> T + Send + 'static) -> Outcome<T> {
        if let Some(rx) = &self.running {
            match rx.try_recv() {
                // the earlier job came back late (or panicked): the way is free again
                Ok(_) | Err(TryRecvError::Disconnected) => self.running = None,
                Err(TryRecvError::Empty) => return Outcome::Busy,
            }
        }
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(job());
        });
        match rx.recv_timeout(self.limit) {
            Ok(v) => Outcome::Done(v),
            Err(RecvTimeoutError::Timeout) => {
                self.running = Some(rx);
                Outcome::TimedOut
            }
            Err(RecvTimeoutError::Disconnected) => Outcome::Failed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;

    const LIMIT: Duration = Duration::from_millis(50);

    #[test]
    fn a_job_that_returns_in_time_gives_its_value() {
        let mut b = Bounded::new(Duration::from_secs(5));
        assert_eq!(b.run(|| 7), Outcome::Done(7));
        assert_eq!(b.run(|| 8), Outcome::Done(8));
    }

    #[test]
    fn a_hung_job_blocks_new_ones_until_it_returns() {
        let started = Arc::new(AtomicUsize::new(0));
        let (release, gate) = mpsc::channel::<()>();
        let mut b = Bounded::new(LIMIT);
        let s = started.clone();
        let hung = b.run(move || {
            s.fetch_add(1, Ordering::SeqCst);
            gate.recv().ok();
            1
        });
        assert_eq!(hung, Outcome::TimedOut);
        // while the first is stuck, later calls start nothing
        for _ in 0..3 {
            let s = started.clone();
            assert_eq!(
                b.run(move || {
                    s.fetch_add(1, Ordering::SeqCst);
                    2
                }),
                Outcome::Busy
            );
        }
        assert_eq!(started.load(Ordering::SeqCst), 1, "a second job started beside the hung one");
        // once it returns, the next call runs again
        release.send(()).unwrap();
        let mut outcome = Outcome::Busy;
        for _ in 0..200 {
            let s = started.clone();
            outcome = b.run(move || {
                s.fetch_add(1, Ordering::SeqCst);
                3
            });
            if outcome != Outcome::Busy {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(outcome, Outcome::Done(3));
        assert_eq!(started.load(Ordering::SeqCst), 2);
    }

    #[test]
    fn a_job_that_panics_is_a_failure_not_a_hang() {
        let mut b: Bounded<usize> = Bounded::new(Duration::from_secs(5));
        assert_eq!(b.run(|| panic!("cleanup failed")), Outcome::Failed);
        assert_eq!(b.run(|| 4), Outcome::Done(4));
    }
}
