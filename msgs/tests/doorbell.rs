//! A `Waiter` also wakes on its `Doorbell`, rung from another thread (a gateway's Zenoh
//! callbacks), and not otherwise: ticks aside, it sleeps.

#![cfg(feature = "ipc")]

use msgs::ipc::{Bus, Doorbell, Flow, Waiter, Wake};
use std::sync::Arc;
use std::time::Duration;

#[test]
fn a_doorbell_wakes_the_waiter_from_another_thread() {
    let run = format!("tdoorbell{}", std::process::id());
    let bus = Bus::new_on(&run, "doorbell-test", 0).unwrap();
    let bus = bus.with_limits(msgs::ipc::Limits::for_run(1, 1, 1));
    let listener = bus.listener("doorbell/test").unwrap();
    let bell = Arc::new(Doorbell::new().unwrap());
    // a long tick: any wake-up within it is the bell's
    let mut waiter = Waiter::new(vec![listener], Duration::from_secs(30)).unwrap().with_doorbell(bell.clone());
    let ringer = {
        let bell = bell.clone();
        std::thread::spawn(move || {
            for _ in 0..3 {
                std::thread::sleep(Duration::from_millis(50));
                bell.ring();
            }
        })
    };
    let mut wakes = Vec::new();
    let end = waiter
        .run_fired(|wake, _, fired| {
            wakes.push((wake, fired.to_vec()));
            Ok::<_, msgs::ipc::IpcError>(if wakes.len() > 3 { Flow::Stop } else { Flow::Continue })
        })
        .unwrap();
    ringer.join().unwrap();
    assert_eq!(end, Wake::Activity);
    // the first call is the initial one; then one per ring, none a tick, no listener fired
    assert_eq!(wakes.len(), 4, "{wakes:?}");
    assert!(wakes[1..].iter().all(|(w, f)| *w == Wake::Activity && f == &vec![false]), "{wakes:?}");
    drop(waiter);
    drop(bus);
    msgs::ipc::remove_run_files(&run);
}
