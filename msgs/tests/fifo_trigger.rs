//! The event trigger of the vendored iceoryx2-cal (`vendor/iceoryx2-cal`,
//! `src/event/trigger/fifo.rs`): on Linux a notification is one byte written to a named
//! FIFO that the listener created, not a datagram to a unix socket
//! (docs/upstream-iceoryx2-fifo-trigger.md). Checked through the public ports, on the files
//! they leave in the run's namespace.

#![cfg(feature = "ipc")]

mod common;

use common::Files;
use msgs::ipc::iceoryx2::port::update_connections::UpdateConnections;
use msgs::ipc::{Bus, Limits, Listener};
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Every FIFO of run `run` under the user's iceoryx2 root (`/dev/shm/swarm-UID`).
fn fifos(run: &str) -> Vec<PathBuf> {
    fn walk(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            let Ok(t) = e.file_type() else { continue };
            if t.is_dir() {
                walk(&e.path(), prefix, out);
            } else if t.is_fifo() && e.file_name().to_string_lossy().starts_with(prefix) {
                out.push(e.path());
            }
        }
    }
    let mut out = Vec::new();
    walk(Path::new(msgs::ipc::user_dir()), &msgs::service::iox_prefix(run), &mut out);
    out
}

/// Bytes waiting in a descriptor (`FIONREAD`).
fn unread(fd: i32) -> i32 {
    let mut n: libc::c_int = 0;
    // SAFETY: FIONREAD writes one int.
    assert_eq!(unsafe { libc::ioctl(fd, libc::FIONREAD, &mut n) }, 0);
    n
}

fn readable(fd: i32) -> bool {
    let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    // SAFETY: one valid pollfd, timeout 0.
    unsafe { libc::poll(&mut p, 1, 0) > 0 }
}

fn fd_of(l: &Listener) -> i32 {
    use msgs::ipc::iceoryx2::prelude::FileDescriptorBased;
    // SAFETY: only read while the listener lives.
    unsafe { l.file_descriptor().native_handle() }
}

#[test]
fn a_listener_waits_on_a_private_fifo_that_holds_one_byte_however_many_notify() {
    let run = format!("tfifo{}", std::process::id());
    let _files = Files(run.clone());
    let bus = Bus::new_on(&run, "fifo-test", 0).unwrap().with_limits(Limits::for_run(1, 1, 1));
    let listener = bus.listener("fifo/test").unwrap();
    let notifier = bus.notifier("fifo/test").unwrap();

    // the listener's trigger is a FIFO, the owner's alone
    let found = fifos(&run);
    assert_eq!(found.len(), 1, "one FIFO for one listener: {found:?}");
    let mode = std::fs::metadata(&found[0]).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "{} has mode {mode:o}", found[0].display());

    let fd = fd_of(&listener);
    // SAFETY: F_GETFL on a live descriptor.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    assert!(flags & libc::O_NOATIME != 0, "the listener's reads update the FIFO's access time (flags {flags:o})");
    assert!(!readable(fd), "readable before any notification");
    assert_eq!(notifier.notify().unwrap(), 1, "one listener notified");
    assert!(readable(fd), "a notification leaves the descriptor readable");
    // more notifications before the listener drains: still one byte (the listener is
    // NOTIFIED, so a notifier only activates), and one wake-up
    for _ in 0..1000 {
        notifier.notify().unwrap();
    }
    assert_eq!(unread(fd), 1, "one byte per wake-up, not per notification");
    let mut ids = Vec::new();
    listener.try_wait(|id| ids.push(id.id.as_value())).unwrap();
    assert!(!ids.is_empty() && ids.iter().all(|&i| i == 0), "{ids:?}");
    assert!(!readable(fd), "the drain empties the FIFO");
    assert_eq!(unread(fd), 0);
    // and the next notification wakes it again
    notifier.notify().unwrap();
    assert!(readable(fd));

    // the listener takes its FIFO with it; a notifier then reaches nobody, without an error
    drop(listener);
    assert!(fifos(&run).is_empty(), "the FIFO outlived its listener: {:?}", fifos(&run));
    assert_eq!(notifier.notify().unwrap(), 0);
}

#[test]
fn a_notifier_that_outlives_its_listener_gets_no_signal_and_no_error() {
    // Writing to a FIFO without a reader raises SIGPIPE; the process must not die of it
    // (Rust ignores SIGPIPE) and the notifier must drop the connection, not fail.
    // whatever the runtime set, a run's process ignores SIGPIPE (`ignore_stray_signals`)
    // SAFETY: setting and reading a signal's disposition has no memory-safety preconditions.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    msgs::ipc::ignore_stray_signals();
    // SAFETY: as above; the disposition is put back at once.
    let was = unsafe { libc::signal(libc::SIGPIPE, libc::SIG_IGN) };
    assert_eq!(was, libc::SIG_IGN, "SIGPIPE is not ignored after ignore_stray_signals");
    let run = format!("tfifogone{}", std::process::id());
    let _files = Files(run.clone());
    let bus = Bus::new_on(&run, "fifo-gone-test", 0).unwrap().with_limits(Limits::for_run(1, 1, 1));
    let notifier = bus.notifier("fifo/gone").unwrap();
    let listener = bus.listener("fifo/gone").unwrap();
    notifier.update_connections().unwrap();
    let path = fifos(&run).pop().expect("the listener's FIFO");
    // the listener's descriptor closes, its files stay: as a killed process leaves them
    let raw = fd_of(&listener);
    std::mem::forget(listener);
    // SAFETY: the forgotten listener's descriptor is closed once, here, and not used again.
    assert_eq!(unsafe { libc::close(raw) }, 0);
    assert!(path.exists());
    // the FIFO now has no reader: the write fails with EPIPE, which is `Disconnected`, and
    // iceoryx2 drops the connection; the notification reaches nobody
    let reached = notifier.notify().unwrap();
    assert_eq!(reached, 0, "a listener without a reader was counted as notified");
    // a notifier opened now cannot connect to it (no reader): it opens without the connection
    let late = bus.notifier("fifo/gone").unwrap();
    assert_eq!(late.notify().unwrap(), 0);
    let _ = std::fs::remove_file(&path);
}
