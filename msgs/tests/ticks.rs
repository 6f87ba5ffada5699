//! A `Waiter`'s tick: it backs off while only ticks wake the process, and a tick on which the
//! process found work that no notification announced is counted as a healed wake-up and keeps
//! the tick short, so a wake-up lost anywhere (not only in iceoryx2) costs one base tick.

#![cfg(feature = "ipc")]

use msgs::ipc::{Bus, Flow, Waiter, Wake};
use std::time::Duration;

const MS: Duration = Duration::from_millis(1);

#[test]
fn idle_ticks_back_off_and_ticks_that_find_work_stay_short() {
    let run = format!("tticks{}", std::process::id());
    let bus = Bus::new_on(&run, "ticks-test", 0).unwrap().with_limits(msgs::ipc::Limits::for_run(1, 1, 1));
    // a listener nobody notifies: every wake-up is a tick
    let listener = bus.listener("ticks/test").unwrap();
    let mut waiter = Waiter::new(vec![listener], 10 * MS).unwrap().with_idle_backoff(160 * MS);

    let mut idle = Vec::new();
    waiter
        .run(|wake, s| {
            if wake == Wake::Tick {
                idle.push(s.interval);
            }
            Ok::<_, msgs::ipc::IpcError>(if idle.len() == 6 { Flow::Stop } else { Flow::Continue })
        })
        .unwrap();
    assert_eq!(idle, [20 * MS, 40 * MS, 80 * MS, 160 * MS, 160 * MS, 160 * MS], "idle ticks double up to the maximum");
    assert_eq!(waiter.stats().healed, 0, "a tick that finds nothing heals nothing");

    let mut busy = Vec::new();
    waiter
        .run(|wake, s| {
            if wake == Wake::Tick {
                busy.push(s.interval);
            }
            Ok::<_, msgs::ipc::IpcError>(match busy.len() {
                6 => Flow::Stop,
                0 => Flow::Continue,
                _ => Flow::Progressed,
            })
        })
        .unwrap();
    // the first tick backs off (nothing was found before it); each one after finds work
    assert_eq!(busy[0], 20 * MS);
    assert!(busy[1..].iter().all(|&i| i == 10 * MS), "ticks that find work stay at the base tick: {busy:?}");
    assert_eq!(waiter.stats().healed, 5, "each tick on which work was found (the first call is no tick)");

    // A tick that comes just before a notification: the work it finds was announced (the
    // notification is pending once the work is done), so nothing was lost and nothing healed.
    let notifier = bus.notifier("ticks/test").unwrap();
    let (healed, early) = (waiter.stats().healed, waiter.stats().early_ticks);
    let mut wakes = Vec::new();
    waiter
        .run(|wake, _| {
            wakes.push(wake);
            Ok::<_, msgs::ipc::IpcError>(match wakes.len() {
                1 => Flow::Continue,
                // the first tick: the sender published and is about to notify
                2 => {
                    msgs::ipc::notify(&notifier);
                    Flow::Progressed
                }
                _ => Flow::Stop,
            })
        })
        .unwrap();
    assert_eq!(wakes[1], Wake::Tick);
    assert_eq!(wakes[2], Wake::Activity, "the notification wakes the waiter next: {wakes:?}");
    assert_eq!((waiter.stats().healed, waiter.stats().early_ticks), (healed, early + 1), "a tick ahead of its notification is no heal");
    drop(notifier);
    drop(waiter);
    drop(bus);
    msgs::ipc::remove_run_files(&run);
}

/// A tick finds work (`Progressed`) that no notification announced yet; a notification
/// comes `late` later, on another thread. What the waiter makes of it depends on what that
/// notification finds: nothing (its work was done by the tick: an early tick) or new work
/// (the first work's notification never came: a heal). Returns (healed, early ticks).
fn late_notification(name: &str, late: Duration, second_finds_work: bool) -> (u64, u64) {
    let run = format!("t{name}{}", std::process::id());
    let bus = Bus::new_on(&run, "ticks-test", 0).unwrap().with_limits(msgs::ipc::Limits::for_run(1, 1, 1));
    let listener = bus.listener("ticks/late").unwrap();
    let mut waiter = Waiter::new(vec![listener], 10 * MS).unwrap();
    let (go, went) = std::sync::mpsc::channel::<()>();
    let sender_run = run.clone();
    let sender = std::thread::spawn(move || {
        let bus = Bus::new_on(&sender_run, "ticks-sender", 0).unwrap().with_limits(msgs::ipc::Limits::for_run(1, 1, 1));
        let notifier = bus.notifier("ticks/late").unwrap();
        went.recv().unwrap();
        std::thread::sleep(late);
        msgs::ipc::notify(&notifier);
    });
    let mut wakes = Vec::new();
    waiter
        .run(|wake, _| {
            wakes.push(wake);
            Ok::<_, msgs::ipc::IpcError>(match wakes.len() {
                1 => Flow::Continue,
                // the tick finds the sender's work before its notification was sent
                2 => {
                    go.send(()).unwrap();
                    Flow::Progressed
                }
                3 if second_finds_work => Flow::Progressed,
                3 => Flow::Continue,
                _ => Flow::Stop,
            })
        })
        .unwrap();
    sender.join().unwrap();
    assert_eq!(&wakes[1..3], [Wake::Tick, Wake::Activity], "the tick, then the notification: {wakes:?}");
    let s = waiter.stats();
    drop(waiter);
    drop(bus);
    msgs::ipc::remove_run_files(&run);
    (s.healed, s.early_ticks)
}

#[test]
fn a_notification_that_comes_after_its_work_was_done_on_a_tick_is_no_heal() {
    // the sender was preempted between publishing and notifying for 3 ms (within the tick)
    assert_eq!(late_notification("late", 3 * MS, false), (0, 1), "the notification found its work done: an early tick");
}

#[test]
fn a_notification_that_brings_new_work_after_a_tick_found_unannounced_work_counts_the_heal() {
    // the first work's notification was lost; the one that came announces other work
    assert_eq!(late_notification("lost", 3 * MS, true), (1, 0), "the tick healed a lost notification");
}
