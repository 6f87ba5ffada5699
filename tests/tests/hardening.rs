//! Faults and input a run must survive: a reused run name, signals other than SIGINT and
//! SIGTERM, a place agent killed during the handshake, a UAV and a place agent dying
//! together. Each run must end well and write the in-process folder.

use crate::common::*;
use std::path::Path;
use std::time::{Duration, Instant};

fn kill(pid: i32, sig: i32) {
    // SAFETY: pids of our own orchestrator child and its agents, read from its run folder.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0, "kill({pid}, {sig})");
}

fn all_pids(dir: &Path) -> Vec<i32> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("agents.json")).unwrap()).unwrap();
    let mut p: Vec<i32> = v["agents"].as_array().unwrap().iter().map(|a| a["pid"].as_i64().unwrap() as i32).collect();
    p.push(v["orchestrator"].as_i64().unwrap() as i32);
    p
}

/// A second run with the name of a live one is refused at once (exit 2), touches nothing,
/// and the live run finishes unharmed.
#[test]
fn a_run_name_in_use_is_refused_and_the_live_run_is_unharmed() {
    let run = run_name("inuse");
    let d = tmp_dir("inuse");
    let args = ["--scenario", "paper-50", "--steps", "1500", "--tiles", "2x2", "--lookahead", "2"];
    let mut g = start_run(&run, &args, &d.join("live"));
    let second = d.join("second");
    let mut a = args.to_vec();
    a.extend(["--run-name", &run, "--out", second.to_str().unwrap()]);
    let o = run_to_end(orchestrator(&a), Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&run) && err.contains("in use"), "{err}");
    assert!(!second.exists(), "the refused run created its folder");
    let st = wait_run(&mut g, &d.join("live"), Duration::from_secs(120), "the live run");
    assert!(st.success(), "the live run failed after a second run tried its name");
    in_process_run(&args, &d.join("ref"));
    assert_same_run(&d.join("ref"), &d.join("live"));
    // the name is free again once the run has ended (a SIGKILLed holder frees it too: the
    // kernel drops the lock)
    let again = d.join("again");
    let b = ["--scenario", "paper-50", "--steps", "20", "--tiles", "2x2", "--run-name", &run, "--out", again.to_str().unwrap()];
    let o = run_to_end(orchestrator(&b), Duration::from_secs(60));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

/// SIGUSR1, SIGURG and SIGCONT reach every process of a run while it runs; then every
/// process is stopped for longer than a UAV's 5 s query timeout (SIGSTOP: what Ctrl-Z does
/// to a foreground job; a SIGTSTP sent by `kill` may be discarded outside a terminal) and
/// continued; then SIGTSTP and SIGCONT. None of it ends the run, and the folder is the
/// in-process one.
#[test]
fn signals_other_than_int_and_term_never_end_a_run() {
    let run = run_name("signals");
    let d = tmp_dir("signals");
    let args = ["--scenario", "paper-50", "--steps", "3000", "--tiles", "2x2", "--lookahead", "1"];
    let out = d.join("multi");
    let mut g = start_run(&run, &args, &out);
    let pids = all_pids(&out);
    for sig in [libc::SIGUSR1, libc::SIGURG, libc::SIGCONT] {
        pids.iter().for_each(|&p| kill(p, sig));
    }
    pids.iter().for_each(|&p| kill(p, libc::SIGSTOP));
    let recorded = std::fs::read_to_string(out.join("metrics.csv")).map(|m| m.lines().count().saturating_sub(1)).unwrap_or(0);
    assert!(recorded < 3000, "the run ended before it could be stopped: raise --steps");
    std::thread::sleep(Duration::from_secs(6));
    pids.iter().for_each(|&p| kill(p, libc::SIGCONT));
    for sig in [libc::SIGTSTP, libc::SIGCONT] {
        // SAFETY: our own processes, as above; the run may have ended meanwhile (ESRCH).
        pids.iter().for_each(|&p| unsafe {
            libc::kill(p, sig);
        });
    }
    let st = wait_run(&mut g, &out, Duration::from_secs(120), "a signalled run");
    assert!(st.success(), "the run ended with {st}: {}", stderr(&mut g));
    assert!(fault_events(&out).is_empty(), "agents died: {:?}", fault_events(&out));
    in_process_run(&args, &d.join("ref"));
    assert_same_run(&d.join("ref"), &out);
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

/// A place agent killed before the clock starts is started again; the run is whole.
#[test]
fn a_place_agent_killed_during_the_handshake_is_started_again() {
    let run = run_name("handshake");
    let d = tmp_dir("handshake");
    let out = d.join("multi");
    let args = ["--scenario", "paper-50", "--steps", "200", "--tiles", "2x2"];
    let mut g = Guard::default();
    g.own_run(&run);
    let mut a = args.to_vec();
    a.extend(["--run-name", &run, "--out", out.to_str().unwrap()]);
    let mut c = orchestrator(&a);
    c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
    let orch = g.spawn(c);
    // the agents are the orchestrator's children: the first place agent to appear dies
    let t = std::time::Instant::now();
    let victim = loop {
        if let Some(p) = children_of(orch).into_iter().find(|&p| exe_name(p).as_deref() == Some("place-agent")) {
            break p;
        }
        assert!(t.elapsed() < Duration::from_secs(30), "no place agent started");
        std::thread::sleep(Duration::from_millis(1));
    };
    kill(victim, libc::SIGKILL);
    let st = wait_run(&mut g, &out, Duration::from_secs(120), "a run whose place agent died in the handshake");
    assert!(st.success(), "the run failed: {}", stderr(&mut g));
    in_process_run(&args, &d.join("ref"));
    assert_same_run(&d.join("ref"), &out);
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

/// A UAV and a place agent SIGKILLed together: both are replaced, the UAV resumes where the
/// roll-back puts it, and the folder is the in-process one.
#[test]
fn a_uav_and_a_place_agent_dying_together_recover_to_the_same_bits() {
    let run = run_name("together");
    let d = tmp_dir("together");
    let out = d.join("multi");
    let args = ["--scenario", "paper-50", "--steps", "1200", "--tiles", "2x2"];
    let mut g = start_run(&run, &args, &out);
    std::thread::sleep(Duration::from_millis(150));
    let place = agent_pid(&out, "tile", "0,1".into()).expect("tile 0,1");
    let uav = agent_pid(&out, "id", 4.into()).expect("uav 4");
    kill(place, libc::SIGKILL);
    kill(uav, libc::SIGKILL);
    let st = wait_run(&mut g, &out, Duration::from_secs(120), "a run with a UAV and a place agent killed together");
    assert!(st.success(), "the run failed: {}", stderr(&mut g));
    let s = summary(&out);
    let restarts = s["runtime"]["restarts"].as_u64().unwrap();
    assert!((2..=4).contains(&restarts), "{restarts} restarts (2 expected): {}", s["runtime"]);
    in_process_run(&args, &d.join("ref"));
    assert_same_run(&d.join("ref"), &out);
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

/// A place agent and a UAV started by hand with the run's name but not its token are not
/// adopted: they give up, and the run goes on with its own agents, unharmed.
#[test]
fn impostors_without_the_run_token_are_ignored() {
    let run = run_name("impostor");
    let d = tmp_dir("impostor");
    let out = d.join("multi");
    let args = ["--scenario", "paper-50", "--steps", "1500", "--tiles", "2x2", "--lookahead", "2"];
    let mut g = start_run(&run, &args, &out);
    for (bin, extra) in [("place-agent", ["--tile", "0,0"]), ("uav-agent", ["--id", "3"])] {
        let mut c = std::process::Command::new(exe(bin));
        c.env_remove("SWARM_RUN_TOKEN").args(["--run", &run, "--connect-timeout-ms", "3000"]).args(extra);
        c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
        let o = run_to_end(c, Duration::from_secs(30));
        assert!(!o.status.success(), "{bin} impostor was adopted: {}", String::from_utf8_lossy(&o.stderr));
    }
    let st = wait_run(&mut g, &out, Duration::from_secs(120), "a run with impostors");
    assert!(st.success(), "the run failed: {}", stderr(&mut g));
    let s = summary(&out);
    assert_eq!(s["runtime"]["restarts"], 0, "{}", s["runtime"]);
    assert!(fault_events(&out).is_empty(), "{:?}", fault_events(&out));
    in_process_run(&args, &d.join("ref"));
    assert_same_run(&d.join("ref"), &out);
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

/// SIGTERM to `launch-scripts/run.sh` alone: the script passes it on, the orchestrator stops
/// cleanly (whole lines in every file, no completion marker, a message that says where it
/// stopped), and nothing is left behind.
#[test]
fn sigterm_to_run_sh_stops_the_run_cleanly() {
    /// The script, asked to stop (SIGTERM, which it passes on) when the test ends, however.
    struct Script(std::process::Child);
    impl Drop for Script {
        fn drop(&mut self) {
            // SAFETY: our own child.
            unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
            for _ in 0..200 {
                if let Ok(Some(_)) = self.0.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let run = run_name("runsh");
    let d = tmp_dir("runsh");
    let out = d.join("out");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch-scripts/run.sh");
    let mut c = std::process::Command::new(script);
    c.env("SWARM_BIN", bin_dir()).args(["--scenario", "paper-50", "--steps", "3000", "--tiles", "2x2", "--lookahead", "1"]);
    c.args(["--quiet", "--run-name", &run, "--out", out.to_str().unwrap()]);
    c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
    let mut s = Script(c.spawn().expect("run.sh starts"));
    wait_for_start(&out);
    let rows = || std::fs::read_to_string(out.join("metrics.csv")).map(|m| m.lines().count().saturating_sub(1)).unwrap_or(0);
    while rows() < 10 {
        assert!(s.0.try_wait().unwrap().is_none(), "run.sh ended before it could be signalled");
        std::thread::sleep(Duration::from_millis(5));
    }
    kill(s.0.id() as i32, libc::SIGTERM);
    let t = Instant::now();
    let st = loop {
        if let Some(st) = s.0.try_wait().unwrap() {
            break st;
        }
        assert!(t.elapsed() < Duration::from_secs(60), "run.sh did not end within 60 s of SIGTERM");
        std::thread::sleep(Duration::from_millis(10));
    };
    let err = s.0.stderr.take().map(|e| read_for(e, Duration::from_secs(30))).unwrap_or_default();
    assert_eq!(st.code(), Some(143), "{err}");
    assert!(err.contains("interrupted at step"), "the orchestrator did not say where it stopped: {err}");
    let traj = std::fs::read(out.join("trajectories.csv")).unwrap();
    assert!(traj.ends_with(b"\n"), "trajectories.csv ends mid-line");
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert!(metrics.ends_with('\n'), "metrics.csv ends mid-line");
    for (i, r) in metrics.lines().skip(1).enumerate() {
        assert!(r.starts_with(&format!("{},", i + 1)) && r.split(',').count() == 5, "metrics row {i}: {r}");
    }
    assert!(rows() < 3000, "the run finished before the signal");
    assert!(!out.join("complete.json").exists(), "an interrupted folder looks complete");
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

fn children_of(pid: u32) -> Vec<i32> {
    std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|p| p.parse().ok())
        .collect()
}

fn exe_name(pid: i32) -> Option<String> {
    std::fs::read_link(format!("/proc/{pid}/exe")).ok()?.file_name().map(|n| n.to_string_lossy().into_owned())
}

/// What the orchestrator (child 0) printed on stderr, once it has ended.
fn stderr(g: &mut Guard) -> String {
    g.children[0].stderr.take().map(|e| read_for(e, Duration::from_secs(30))).unwrap_or_default()
}

/// Navigation: the leader and a follower SIGKILLed together are both restarted, the
/// followers get the leader's beacons again, and the folder is the in-process one.
#[test]
fn the_leader_and_a_follower_dying_together_recover_to_the_same_bits() {
    let run = run_name("navpair");
    let d = tmp_dir("navpair");
    let out = d.join("multi");
    let args = ["--scenario", "nav-100", "--seed", "2", "--steps", "300", "--tiles", "2x2", "--lookahead", "2"];
    let mut g = start_run(&run, &args, &out);
    let rows = || std::fs::read_to_string(out.join("metrics.csv")).map(|m| m.lines().count().saturating_sub(1)).unwrap_or(0);
    while rows() < 20 {
        assert!(g.children[0].try_wait().unwrap().is_none(), "the run ended before the kill");
        std::thread::sleep(Duration::from_millis(2));
    }
    let leader = agent_pid(&out, "id", 0.into()).expect("uav 0");
    let follower = agent_pid(&out, "id", 3.into()).expect("uav 3");
    kill(leader, libc::SIGKILL);
    kill(follower, libc::SIGKILL);
    let st = wait_run(&mut g, &out, Duration::from_secs(120), "a run whose leader and a follower died together");
    assert!(st.success(), "the run failed: {}", stderr(&mut g));
    let restarted = fault_events(&out).iter().filter(|e| e["event"] == "agent_restarted").count();
    assert!(restarted >= 2, "{:?}", fault_events(&out));
    in_process_run(&args, &d.join("ref"));
    assert_same_run(&d.join("ref"), &out);
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}
