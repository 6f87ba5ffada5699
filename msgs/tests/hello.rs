//! An agent's hello that reaches no server (the config service exists before the
//! orchestrator's server port does, or that port went away) is sent again: the agent gets
//! its configuration from the server that answers, instead of timing out.

#![cfg(feature = "ipc")]

mod common;

use common::Files;
use msgs::ipc::{self, Bus};
use msgs::{service, RunConfig, Scenario, Tiling};
use std::time::{Duration, Instant};

fn config() -> RunConfig {
    let scenario = Scenario::preset("paper-50").expect("a preset");
    let (w, h) = (scenario.width, scenario.height);
    RunConfig {
        scenario,
        tiling: Tiling::single(w, h),
        steps: 10,
        dump_steps: vec![],
        lookahead: 8,
        resume: None,
        orchestrator_pid: std::process::id(),
        epoch: 0,
        tile_resume: None,
        checkpoints: false,
        lose_at: 0,
        lose_uavs: vec![],
        hosts: 1,
        sched: msgs::Sched::Batch,
    }
}

#[test]
fn a_hello_nobody_answered_is_sent_again() {
    let run = format!("thello{}", std::process::id());
    let _files = Files(run.clone());
    let cfg = config();
    let orch = Bus::new_on(&run, "orchestrator", 0).unwrap().for_run(&cfg);
    let first = orch.server(&service::config_served(&cfg)).unwrap();
    let agent = {
        let run = run.clone();
        std::thread::spawn(move || {
            let bus = Bus::new_on(&run, "agent", 0).unwrap();
            ipc::fetch_config(&bus, msgs::Role::Uav(0), Duration::from_secs(20)).map(|(c, _)| c)
        })
    };
    // The first hello reaches a server that never answers and goes away, as one would that
    // was not ready yet.
    let deadline = Instant::now() + Duration::from_secs(20);
    let hello = loop {
        if let Some((h, request)) = first.receive(orch.run).unwrap() {
            drop(request);
            break h.unwrap();
        }
        assert!(Instant::now() < deadline, "no hello arrived");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(!hello.ready);
    drop(first);
    let second = orch.server(&service::config_served(&cfg)).unwrap();
    let answered = loop {
        if let Some((h, request)) = second.receive(orch.run).unwrap() {
            assert_eq!(h.unwrap(), hello, "the same hello, sent again");
            request.respond(orch.run, &cfg).unwrap();
            break true;
        }
        if agent.is_finished() {
            break false;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let got = agent.join().unwrap();
    assert!(answered, "the hello was never sent again: {got:?}");
    assert_eq!(got.unwrap(), cfg);
    drop((second, orch));
}
