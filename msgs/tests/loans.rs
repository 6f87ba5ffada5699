//! What a step does on the run's ports allocates nothing once they are warm: a loan of a
//! sample, a request or a response takes its location from the port's pool
//! (`vendor/iceoryx2`, `ChunkLocationPool`; upstream allocated one per loan), and a notifier
//! connected ahead of time (`ipc::connect`) opens nothing on its first notification. A loan
//! is still given back by its last holder, and a port that goes while one of its loans is
//! held still leaves no file behind. Counted with the allocator the agents run under, on the
//! test's own thread (`msgs::alloc::this_thread`).

#![cfg(feature = "ipc")]

mod common;

use common::Files;
use msgs::ipc::iceoryx2::prelude::*;
use msgs::ipc::{self, Bus, Limits};
use msgs::{service, Scenario, TileId, Tiling};
use std::path::{Path, PathBuf};

#[global_allocator]
static ALLOC: msgs::alloc::Counting<std::alloc::System> = msgs::alloc::Counting::new(std::alloc::System);

/// Every file of run `run` under the user's iceoryx2 root.
fn files(run: &str) -> Vec<PathBuf> {
    fn walk(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            match e.file_type() {
                Ok(t) if t.is_dir() => walk(&e.path(), prefix, out),
                Ok(_) if e.file_name().to_string_lossy().starts_with(prefix) => out.push(e.path()),
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    walk(Path::new(ipc::user_dir()), &service::iox_prefix(run), &mut out);
    // and the files in /dev/shm itself (iceoryx2's shared memory)
    walk(Path::new("/dev/shm"), &service::iox_prefix(run), &mut out);
    out.sort();
    out.dedup();
    out
}

#[test]
fn samples_requests_and_responses_allocate_nothing_once_the_ports_are_warm() {
    let run = format!("tloans{}", std::process::id());
    let _files = Files(run.clone());
    let s = Scenario::preset("paper-50").expect("a preset");
    let tiling = Tiling::even(s.width, s.height, 2, 1, 1).expect("2x1 tiles");
    let bus = Bus::new_on(&run, "loans", 0).unwrap().with_limits(Limits::for_run(2, 1, 8));
    let (t, other) = (TileId::new(0, 0), TileId::new(1, 0));
    let publisher = bus.publisher(&service::tile_neighbours(&s, &tiling, t)).unwrap();
    let subscriber = bus.subscriber(&service::tile_neighbours(&s, &tiling, t)).unwrap();
    let server = bus.server(&service::tile_requests(&s, other)).unwrap();
    let client = bus.client(&service::tile_requests(&s, other)).unwrap();

    // one round: a sample published and read, a request sent, answered, and read
    let round = |i: u32| -> (usize, usize, usize) {
        let payload = i.to_le_bytes();
        publisher.send_bytes(&payload).unwrap();
        let mut got = 0;
        subscriber
            .take_while(|b| {
                got += usize::from(b == payload);
                true
            })
            .unwrap();
        let reply = client.request_bytes(&payload).unwrap();
        let mut served = 0;
        while let Some(request) = server.receive_raw().unwrap() {
            request.respond_bytes(&(i + 1).to_le_bytes()).unwrap();
            served += 1;
        }
        let mut answered = 0;
        reply
            .receive_bytes(|b| {
                answered += usize::from(b == (i + 1).to_le_bytes());
            })
            .unwrap();
        (got, served, answered)
    };
    for i in 0..50 {
        assert_eq!(round(i), (1, 1, 1), "round {i}");
    }
    // far more rounds than any port may have on loan at once: every loan was given back
    let before = msgs::alloc::this_thread();
    let mut ok = 0;
    for i in 50..1050 {
        ok += usize::from(round(i) == (1, 1, 1));
    }
    let allocations = msgs::alloc::this_thread() - before;
    assert_eq!(ok, 1000, "every sample, request and response arrived");
    assert_eq!(allocations, 0, "1,000 rounds of a sample, a request and a response made {allocations} allocations");
}

#[test]
fn a_port_dropped_while_a_loan_is_held_leaves_no_file_once_the_loan_goes() {
    let run = format!("tloandrop{}", std::process::id());
    let _files = Files(run.clone());
    let config = ipc::run_config(&run).unwrap();
    let node = NodeBuilder::new().config(&config).create::<msgs::ipc::iceoryx2::service::ipc::Service>().unwrap();
    let service = node.service_builder(&"loans/drop".try_into().unwrap()).publish_subscribe::<[u8]>().open_or_create().unwrap();
    let before = files(&run);
    let publisher = service.publisher_builder().initial_max_slice_len(64).create().unwrap();
    // a few loans sent, so that the port's pool holds locations
    for _ in 0..4 {
        publisher.loan_slice_uninit(8).unwrap().write_from_slice(&[7u8; 8]).send().unwrap();
    }
    let held = publisher.loan_slice_uninit(8).unwrap().write_from_slice(&[9u8; 8]);
    assert!(files(&run).len() > before.len(), "the publisher made no file of its own");
    drop(publisher);
    // the loan keeps the port's state; its last holder going frees it
    drop(held);
    let after = files(&run);
    assert_eq!(after, before, "the publisher's files outlived it and its loans");
}

#[test]
fn a_notifier_connected_ahead_of_time_allocates_nothing_on_its_first_notification() {
    let run = format!("tconnect{}", std::process::id());
    let _files = Files(run.clone());
    let bus = Bus::new_on(&run, "connect", 0).unwrap().with_limits(Limits::for_run(1, 2, 8));
    // each notifier opened before its listener, as a tile opens its UAVs' before they start
    let early = bus.notifier("connect/a").unwrap();
    let late = bus.notifier("connect/b").unwrap();
    let a = bus.listener("connect/a").unwrap();
    let b = bus.listener("connect/b").unwrap();

    ipc::connect(&early);
    let before = msgs::alloc::this_thread();
    let reached = early.notify().unwrap();
    let connected = msgs::alloc::this_thread() - before;
    assert_eq!(reached, 1, "the connected notifier reached its listener");
    assert_eq!(connected, 0, "the first notification of a connected notifier made {connected} allocations");
    assert_eq!(ipc::drain_events(&a), 1);

    // without it, the first notification opens the listener's trigger on the way
    let before = msgs::alloc::this_thread();
    assert_eq!(late.notify().unwrap(), 1, "the notifier reached its listener");
    let unconnected = msgs::alloc::this_thread() - before;
    assert!(unconnected > 0, "a notifier opened before its listener connected to it on its own");
    assert_eq!(ipc::drain_events(&b), 1);
}
