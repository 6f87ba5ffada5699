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
