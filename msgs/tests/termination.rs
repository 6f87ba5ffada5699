//! A `Waiter` ends its run on SIGINT or SIGTERM (`Wake::Terminate`), wherever the signal
//! lands: during the wait, or between two waits. Any other signal is a spurious wake and a
//! notification still wakes it. Its own binary: the request stays pending for the process.

#![cfg(feature = "ipc")]

use msgs::ipc::{Bus, Flow, Waiter, Wake};
use std::time::Duration;

fn signal_self(sig: i32) {
    // SAFETY: sending a signal to our own process.
    unsafe { libc::kill(libc::getpid(), sig) };
}

#[test]
fn sigterm_ends_the_wait_and_other_signals_do_not() {
    let run = format!("tterm{}", std::process::id());
    let bus = Bus::new_on(&run, "termination-test", 0).unwrap();
    let bus = bus.with_limits(msgs::ipc::Limits::for_run(1, 1, 1));
    let listener = bus.listener("termination/test").unwrap();
    // a long tick: every wake-up within it is a signal's or the notification's
    let mut waiter = Waiter::new(vec![listener], Duration::from_secs(30)).unwrap();
    let r = run.clone();
    let poker = std::thread::spawn(move || {
        // iceoryx2's ports stay on the thread that made them: a node of its own
        let bus = Bus::new_on(&r, "termination-poker", 0).unwrap().with_limits(msgs::ipc::Limits::for_run(1, 1, 1));
        let notifier = bus.notifier("termination/test").unwrap();
        std::thread::sleep(Duration::from_millis(50));
        // SIGURG's default action is to do nothing: a handled-nowhere, harmless signal
        signal_self(libc::SIGURG);
        std::thread::sleep(Duration::from_millis(50));
        msgs::ipc::notify(&notifier);
        std::thread::sleep(Duration::from_millis(50));
        signal_self(libc::SIGTERM);
    });
    let mut wakes = Vec::new();
    let end = waiter
        .run_fired(|wake, _, fired| {
            wakes.push((wake, fired[0]));
            Ok::<_, msgs::ipc::IpcError>(if wakes.len() > 10 { Flow::Stop } else { Flow::Continue })
        })
        .unwrap();
    poker.join().unwrap();
    assert_eq!(end, Wake::Terminate, "{wakes:?}");
    assert!(wakes.iter().all(|(w, _)| *w == Wake::Activity), "no tick within 30 s: {wakes:?}");
    assert_eq!(wakes.iter().filter(|(_, fired)| *fired).count(), 1, "the notification woke it once: {wakes:?}");
    assert!(wakes.len() < 10, "no wake-up without a cause: {wakes:?}");

    // A request that came between two waits is seen by the next wait, and by every later one.
    let mut calls = 0;
    let end = waiter
        .run(|_, _| {
            calls += 1;
            Ok::<_, msgs::ipc::IpcError>(Flow::Continue)
        })
        .unwrap();
    assert_eq!((end, calls), (Wake::Terminate, 1));
    drop(waiter);
    drop(bus);
    msgs::ipc::remove_run_files(&run);
}
