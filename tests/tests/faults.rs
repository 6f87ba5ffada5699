//! Fault injection by SIGKILL: a UAV that dies is restarted at its last cell and heading and
//! the run folder stays identical to an uninterrupted run, apart from the fault events.

use crate::common::*;
use std::path::PathBuf;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Deterministic pseudo-random numbers for choosing victims and moments.
fn lcg(state: &mut u64) -> u64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    *state >> 33
}

/// The in-process reference run of paper-50 (1,500 steps, `seed`) in `<tmp>/in`, then the
/// same run multi-process on 2x2 tiles started into `<tmp>/multi` under a guard.
fn reference_then_start(test: &str, seed: u64, dumps: &str) -> (PathBuf, PathBuf, PathBuf, String, Guard) {
    reference_then_start_with(test, seed, dumps, &[])
}

/// [`reference_then_start`] with `env` set for the multi-process orchestrator.
fn reference_then_start_with(test: &str, seed: u64, dumps: &str, env: &[(&str, &str)]) -> (PathBuf, PathBuf, PathBuf, String, Guard) {
    let d = tmp_dir(test);
    let (a, b) = (d.join("in"), d.join("multi"));
    let seed_s = seed.to_string();
    let common_args = ["--scenario", "paper-50", "--seed", &seed_s, "--steps", "1500", "--dump-fields", dumps];
    let mut args: Vec<&str> = common_args.to_vec();
    args.extend(["--in-process", "--out", a.to_str().unwrap()]);
    let o = run_to_end(orchestrator(&args), Duration::from_secs(120));
    assert!(o.status.success());
    let run = run_name(test);
    let mut g = Guard::default();
    g.own_run(&run);
    let mut args: Vec<&str> = common_args.to_vec();
    args.extend(["--tiles", "2x2", "--run-name", &run, "--out", b.to_str().unwrap()]);
    let mut orch = orchestrator(&args);
    orch.envs(env.iter().copied()).stdout(Stdio::null()).stderr(Stdio::piped());
    g.spawn(orch);
    wait_for_start(&b);
    (d, a, b, run, g)
}

fn kill_uavs_and_compare(test: &str, seed: u64, kills: usize) {
    let (d, a, b, run, mut g) = reference_then_start(test, seed, "700,1500");
    let mut rng = seed;
    let mut done = 0;
    // In a fast minute the run can end before every kill has landed: the kills stop there
    // (the orchestrator's status is kept for `wait_run`), and at least one must have landed.
    let started = Instant::now();
    while done < kills && started.elapsed() < Duration::from_secs(60) && matches!(g.children[0].try_wait(), Ok(None)) {
        std::thread::sleep(Duration::from_millis(40 + lcg(&mut rng) % 120));
        let k = lcg(&mut rng) % 8;
        let Some(pid) = agent_pid(&b, "id", k.into()) else { continue };
        let exe = std::fs::read_link(format!("/proc/{pid}/exe")).ok();
        if !exe.is_some_and(|e| e.ends_with("uav-agent")) {
            continue; // being restarted right now
        }
        // SAFETY: the pid of a UAV our own orchestrator child started, checked just above.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        done += 1;
        // wait for its replacement before the next kill
        let t = Instant::now();
        while agent_pid(&b, "id", k.into()) == Some(pid) && t.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    assert!(done >= 1, "the run ended before the first of {kills} kills");
    let st = wait_run(&mut g, &b, Duration::from_secs(120), "after the kills");
    let out = output_of(g.children.remove(0));
    assert!(st.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&a, &b);
    let faults = fault_events(&b);
    let died = faults.iter().filter(|e| e["event"] == "agent_died").count();
    let restarted = faults.iter().filter(|e| e["event"] == "agent_restarted").count();
    assert!(died >= 1 && died == restarted, "{faults:?}");
    assert_eq!(summary(&b)["runtime"]["restarts"].as_u64().unwrap() as usize, restarted);
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn killed_uavs_are_restarted_and_the_run_stays_identical_seed_1() {
    kill_uavs_and_compare("uavkill1", 1, 3);
}

#[test]
fn killed_uavs_are_restarted_and_the_run_stays_identical_seed_2() {
    kill_uavs_and_compare("uavkill2", 2, 4);
}

/// With --no-respawn the swarm carries on without a dead UAV: the run completes, records
/// when the UAV was lost, and its trajectory stops there while the others go on.
/// On a machine too loaded to give iceoryx2's dead-node cleanup its time, a round can take
/// seconds (forty dead UAVs beside another large run: 4-10 s). A replacement starts only
/// once a round that began after its death is back (it would find the dead one's ports still
/// holding the slots it needs), and meanwhile the other UAVs, whose queries wait for the
/// dead ones, must not take the wait for a lost window (their timeout is 5 s): the
/// orchestrator repeats the clock. Here every round takes 7 s; two UAVs are killed at once.
#[test]
fn a_slow_dead_node_cleanup_delays_the_replacements_and_kills_nobody_else() {
    let delay = 7000;
    let env = [(orchestrator::runtime::supervisor::CLEANUP_DELAY_VAR, "7000")];
    let (d, a, b, run, mut g) = reference_then_start_with("slowclean", 1, "700,1500", &env);
    let recorded = || std::fs::read_to_string(b.join("metrics.csv")).map_or(0, |m| m.lines().count().saturating_sub(1));
    let t = Instant::now();
    while recorded() < 20 {
        assert!(t.elapsed() < Duration::from_secs(60), "the run recorded no steps within 60 s");
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut killed = Vec::new();
    for k in [2u16, 5] {
        let pid = agent_pid(&b, "id", k.into()).expect("uav listed");
        assert!(std::fs::read_link(format!("/proc/{pid}/exe")).ok().is_some_and(|e| e.ends_with("uav-agent")));
        // SAFETY: the pid of a UAV our own orchestrator child started, checked just above.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        killed.push(format!("uav {k}"));
    }
    let st = wait_run(&mut g, &b, Duration::from_secs(180), "after the kills");
    let out = output_of(g.children.remove(0));
    assert!(st.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&a, &b);
    let faults = fault_events(&b);
    let of = |ev: &str| -> Vec<&serde_json::Value> { faults.iter().filter(|e| e["event"] == ev).collect() };
    let mut died: Vec<String> = of("agent_died").iter().map(|e| e["agent"].as_str().unwrap().to_string()).collect();
    died.sort();
    assert_eq!(died, killed, "only the killed UAVs died: {faults:?}");
    let restarts = of("agent_restarted");
    assert_eq!(restarts.len(), 2, "{faults:?}");
    for r in restarts {
        let ms = r["recovery_ms"].as_f64().unwrap();
        assert!(ms >= f64::from(delay), "{} resumed {ms} ms after its death, before the cleanup round was back", r["agent"]);
    }
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn without_respawn_the_swarm_carries_on_without_the_dead_uav() {
    let run = run_name("norespawn");
    let d = tmp_dir("norespawn");
    let out = d.join("out");
    let mut g = start_run(&run, &["--steps", "1500", "--tiles", "2x2", "--no-respawn", "--lookahead", "8"], &out);
    let pid = agent_pid(&out, "id", 2.into()).expect("uav 2 in agents.json");
    std::thread::sleep(Duration::from_millis(100));
    // SAFETY: the pid of a UAV our own orchestrator child started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let st = g.wait(0, Duration::from_secs(120)).expect("the run hung after losing a UAV");
    let o = output_of(g.children.remove(0));
    assert!(st.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let faults = fault_events(&out);
    let lost = faults.iter().find(|e| e["event"] == "agent_lost" && e["agent"] == "uav 2").expect("the loss is recorded");
    let lost_at = lost["step"].as_u64().unwrap();
    let traj = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let last = |k: &str| {
        traj.lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1) == Some(k))
            .map(|l| l.split(',').next().unwrap().parse::<u64>().unwrap())
            .max()
            .unwrap()
    };
    // `step` of the event is the last recorded step when the death was seen; the place agents
    // may be up to the lookahead (8) ahead of the recorder, the UAV one step more.
    assert!(last("2") < 1500 && last("2") <= lost_at + 9, "uav 2 moved until step {} (lost at {lost_at})", last("2"));
    assert_eq!(last("5"), 1500);
    assert_eq!(summary(&out)["runtime"]["lost_uavs"], serde_json::json!([2]));
    drop(g);
    let left = leftover_shm(&run);
    assert!(left.is_empty(), "left behind: {left:?}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Which agents to kill at each moment.
#[derive(Clone, Copy)]
enum Victims {
    /// One random place agent.
    OnePlace,
    /// Two neighbouring place agents at once.
    TwoNeighbours,
    /// A place agent, then its replacement as soon as it appears (a kill during a restart).
    DuringRestart,
}

fn kill_places_and_compare(test: &str, seed: u64, rounds: usize, victims: Victims) {
    let (d, a, b, run, mut g) = reference_then_start(test, seed, "600,1500");
    let tiles = ["0,0", "1,0", "0,1", "1,1"];
    let mut rng = seed * 7919;
    let mut kills = 0;
    for _ in 0..rounds {
        std::thread::sleep(Duration::from_millis(50 + lcg(&mut rng) % 150));
        let i = (lcg(&mut rng) % 4) as usize;
        let chosen: Vec<&str> = match victims {
            Victims::OnePlace | Victims::DuringRestart => vec![tiles[i]],
            Victims::TwoNeighbours => vec![tiles[i], tiles[(i + 1) % 4]],
        };
        let pids: Vec<(usize, i32)> = chosen.iter().filter_map(|t| place_pid(&b, t)).map(|p| (0, p)).collect();
        for (_, pid) in &pids {
            // SAFETY: the pid of a place agent our own orchestrator child started, checked.
            unsafe { libc::kill(*pid, libc::SIGKILL) };
            kills += 1;
        }
        if let Victims::DuringRestart = victims {
            // kill the replacement as soon as it shows up in agents.json
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(5) {
                if let Some(p) = place_pid(&b, chosen[0]) {
                    if pids.iter().all(|(_, old)| *old != p) {
                        // SAFETY: as above, a freshly started replacement of ours.
                        unsafe { libc::kill(p, libc::SIGKILL) };
                        kills += 1;
                        break;
                    }
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        // let the run recover before the next round
        let t0 = Instant::now();
        while fault_events(&b).iter().filter(|e| e["event"] == "agent_restarted").count()
            < fault_events(&b).iter().filter(|e| e["event"] == "agent_died").count()
            && t0.elapsed() < Duration::from_secs(10)
        {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let st = wait_run(&mut g, &b, Duration::from_secs(120), "after the kills");
    let out = output_of(g.children.remove(0));
    assert!(st.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&a, &b);
    let faults = fault_events(&b);
    let died = faults.iter().filter(|e| e["event"] == "agent_died").count();
    assert!(died >= 1 && died <= kills, "{died} deaths for {kills} kills: {faults:?}");
    // every agent that died was replaced (a replacement killed while starting up is
    // replaced again within the same recovery)
    let agents = |ev: &str| -> std::collections::BTreeSet<String> {
        faults.iter().filter(|e| e["event"] == ev).map(|e| e["agent"].as_str().unwrap().to_string()).collect()
    };
    assert_eq!(agents("agent_died"), agents("agent_restarted"), "{faults:?}");
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_killed_place_agent_is_replaced_and_the_run_stays_identical_seed_1() {
    kill_places_and_compare("placekill1", 1, 3, Victims::OnePlace);
}

#[test]
fn a_killed_place_agent_is_replaced_and_the_run_stays_identical_seed_3() {
    kill_places_and_compare("placekill3", 3, 3, Victims::OnePlace);
}

#[test]
fn two_neighbouring_place_agents_killed_at_once_are_both_replaced() {
    kill_places_and_compare("placekill2n", 2, 2, Victims::TwoNeighbours);
}

#[test]
fn a_place_agent_killed_while_it_is_being_replaced_is_replaced_again() {
    kill_places_and_compare("placekillrr", 4, 2, Victims::DuringRestart);
}

/// Agents started by a launch script (not children of the orchestrator): a killed place agent
/// and a killed UAV are still noticed (gone or zombie pid) and replaced, and the run stays
/// identical.
#[test]
fn agents_started_by_a_launcher_are_replaced_too() {
    let d = tmp_dir("external");
    let (a, b) = (d.join("in"), d.join("multi"));
    let o = run_to_end(
        orchestrator(&["--steps", "1200", "--dump-fields", "1200", "--in-process", "--out", a.to_str().unwrap()]),
        Duration::from_secs(120),
    );
    assert!(o.status.success());
    let run = run_name("external");
    let mut g = Guard::default();
    g.own_run(&run);
    let mut orch = orchestrator(&[
        "--steps",
        "1200",
        "--dump-fields",
        "1200",
        "--tiles",
        "2x2",
        "--external-agents",
        "--run-name",
        &run,
        "--out",
        b.to_str().unwrap(),
    ]);
    orch.env("SWARM_RUN_TOKEN", TOKEN).stdout(Stdio::null()).stderr(Stdio::piped());
    g.spawn(orch);
    for t in ["0,0", "1,0", "0,1", "1,1"] {
        let mut c = std::process::Command::new(exe("place-agent"));
        c.env("SWARM_RUN_TOKEN", TOKEN).args(["--run", &run, "--tile", t]);
        g.spawn(c);
    }
    for k in 0..8 {
        let mut c = std::process::Command::new(exe("uav-agent"));
        c.env("SWARM_RUN_TOKEN", TOKEN).args(["--run", &run, "--id", &k.to_string()]);
        g.spawn(c);
    }
    wait_for_start(&b);
    std::thread::sleep(Duration::from_millis(150));
    // children 1..=4 are the place agents, 5.. the UAVs; kill tile 1,0 and UAV 3 (left unreaped)
    let _ = g.children[2].kill();
    std::thread::sleep(Duration::from_millis(400));
    let _ = g.children[5 + 3].kill();
    let st = g.wait(0, Duration::from_secs(120)).expect("the run did not finish");
    let out = output_of(g.children.remove(0));
    assert!(st.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&a, &b);
    let faults = fault_events(&b);
    assert!(faults.iter().any(|e| e["event"] == "agent_restarted" && e["agent"] == "place 1_0"), "{faults:?}");
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}
