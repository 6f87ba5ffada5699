//! Many UAVs killed at once (its own test binary: 105 processes restarting 40 of them are
//! load enough, so it runs beside no other test of the suite).

mod common;
use common::*;
use std::time::{Duration, Instant};

/// Forty of swarm-200's 100 UAVs killed at once mid-run while the tiles hold their queries:
/// place agent 0,0 is stopped first, so every other tile waits for its exchange with the
/// queries of its UAVs (about 25 a tile on 2x2) in hand. A place agent's server must outlive
/// more departed clients with a request still held than a receiving port's few expired
/// connections (iceoryx2 panics when they do not fit: the tiles died with their UAVs, and the
/// roll-back that followed killed UAVs that had just resumed). Forty deaths, forty
/// restarts, no place agent among them, and the folder of the uninterrupted run.
#[test]
fn forty_uavs_killed_at_once_cost_their_restarts_only() {
    let test = "mass-kill";
    let d = tmp_dir(test);
    let (a, b) = (d.join("in"), d.join("multi"));
    let common = ["--scenario", "swarm-200", "--steps", "1000", "--dump-fields", "1000"];
    let mut args = common.to_vec();
    args.extend(["--in-process", "--out", a.to_str().unwrap()]);
    assert!(run_to_end(orchestrator(&args), Duration::from_secs(120)).status.success());
    let run = run_name(test);
    let mut args = common.to_vec();
    args.extend(["--tiles", "2x2"]);
    let mut g = start_run(&run, &args, &b);
    // mid-run: once steps are recorded (agents.json is written before the handshake ends)
    let t = Instant::now();
    let recorded = || std::fs::read_to_string(b.join("metrics.csv")).map_or(0, |m| m.lines().count().saturating_sub(1));
    while recorded() < 20 {
        assert!(t.elapsed() < Duration::from_secs(60), "the run recorded no steps within 60 s");
        std::thread::sleep(Duration::from_millis(10));
    }
    let stopped = place_pid(&b, "0,0").expect("place agent 0,0 listed and running");
    // SAFETY: a place agent our own orchestrator child started (checked by place_pid),
    // stopped and continued below.
    unsafe { libc::kill(stopped, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(300));
    let mut killed = Vec::new();
    for k in 0..40u16 {
        let Some(pid) = agent_pid(&b, "id", k.into()) else { continue };
        if std::fs::read_link(format!("/proc/{pid}/exe")).ok().is_some_and(|e| e.ends_with("uav-agent")) {
            // SAFETY: the pid of a UAV our own orchestrator child started, checked just above.
            unsafe { libc::kill(pid, libc::SIGKILL) };
            killed.push(format!("uav {k}"));
        }
    }
    // SAFETY: as above.
    unsafe { libc::kill(stopped, libc::SIGCONT) };
    assert_eq!(killed.len(), 40, "every UAV listed and running when the tile stopped");
    let st = wait_run(&mut g, &b, Duration::from_secs(180), "after the kills");
    let out = output_of(g.children.remove(0));
    assert!(st.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&a, &b);
    let faults = fault_events(&b);
    let agents = |ev: &str| -> Vec<String> {
        let mut v: Vec<String> = faults.iter().filter(|e| e["event"] == ev).map(|e| e["agent"].as_str().unwrap().to_string()).collect();
        v.sort();
        v
    };
    killed.sort();
    assert_eq!(agents("agent_died"), killed, "only the killed UAVs died, once each: {faults:?}");
    assert_eq!(agents("agent_restarted"), killed, "{faults:?}");
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}
