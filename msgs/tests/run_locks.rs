//! A run's lock files go with the run: the run lock's holder removes `locks/<run>.lock` when
//! it lets go, and the last member out removes `locks/<run>.members` with the run's files.
//! Removing a lock file that others may have opened keeps every lock exclusive, because a
//! locker that finds its file gone after locking it opens the path again
//! (`msgs::ipc::files`).

#![cfg(feature = "ipc")]

use msgs::ipc::{self, Member, RunLock};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

fn lock_path(run: &str, what: &str) -> PathBuf {
    ipc::lock_path(run, what).unwrap()
}

#[test]
fn a_run_lock_and_the_last_member_take_their_files_with_them() {
    let run = format!("tlockgone{}", std::process::id());
    let (lock, members) = (lock_path(&run, "lock"), lock_path(&run, "members"));

    let l = RunLock::acquire(&run).unwrap();
    assert!(lock.exists(), "{} while the lock is held", lock.display());
    assert!(matches!(RunLock::acquire(&run), Err(ipc::IpcError::RunInUse { .. })), "a second holder");
    drop(l);
    assert!(!lock.exists(), "{} left after the lock was let go", lock.display());

    let (a, b) = (Member::join(&run).unwrap(), Member::join(&run).unwrap());
    drop(a);
    assert!(members.exists(), "{} removed while a member is left", members.display());
    drop(b);
    assert!(!members.exists(), "{} left by the last member", members.display());
    assert!(!lock.exists(), "{} left by the last member's tidying", lock.display());

    // the name is free again, and its lock works as before
    let again = RunLock::acquire(&run).unwrap();
    assert!(matches!(RunLock::acquire(&run), Err(ipc::IpcError::RunInUse { .. })));
    drop(again);
}

#[test]
fn removed_lock_files_never_let_two_holders_in() {
    let run = format!("tlockrace{}", std::process::id());
    let holders = Arc::new(AtomicUsize::new(0));
    let (taken, both) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let threads: Vec<_> = (0..4)
        .map(|_| {
            let (run, holders, taken, both) = (run.clone(), holders.clone(), taken.clone(), both.clone());
            std::thread::spawn(move || {
                for _ in 0..50_000 {
                    match RunLock::acquire(&run) {
                        Ok(l) => {
                            if holders.fetch_add(1, Ordering::SeqCst) != 0 {
                                both.fetch_add(1, Ordering::SeqCst);
                            }
                            taken.fetch_add(1, Ordering::SeqCst);
                            std::hint::spin_loop();
                            holders.fetch_sub(1, Ordering::SeqCst);
                            drop(l);
                        }
                        Err(ipc::IpcError::RunInUse { .. }) => std::thread::yield_now(),
                        Err(e) => panic!("{e}"),
                    }
                }
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
    assert!(taken.load(Ordering::SeqCst) > 100, "the lock was taken {} times", taken.load(Ordering::SeqCst));
    assert_eq!(both.load(Ordering::SeqCst), 0, "times two threads held the run lock at once");
    assert!(!lock_path(&run, "lock").exists());
}
