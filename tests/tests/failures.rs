//! Bad input and failing agents: clear errors, non-zero exits, nothing half-written, no hang,
//! no process or shared-memory file left behind.

use crate::common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn stderr_of(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_scenarios_exit_2_naming_key_and_value_and_write_nothing() {
    let d = tmp_dir("badscn");
    let cases = [
        ("e_tau = 1.0\n", "e_tau"),
        ("lambda_th = 0.3\n", "lambda_th"),
        ("colour = 3\n", "colour"),
        ("targets = [[8, 30]]\n", "targets[0]"),
        ("width = 8\n", "width"),
        ("uavs = []\n", "uavs"),
        ("steps = 0\n", "steps"),
    ];
    for (i, (line, key)) in cases.iter().enumerate() {
        let f = d.join(format!("s{i}.toml"));
        std::fs::write(&f, format!("base = \"paper-50\"\n{line}")).unwrap();
        let out = d.join(format!("out{i}"));
        for mode in [&["--in-process"][..], &[][..]] {
            let mut args = vec!["--scenario", f.to_str().unwrap(), "--out", out.to_str().unwrap()];
            args.extend_from_slice(mode);
            let o = run_to_end(orchestrator(&args), Duration::from_secs(30));
            assert_eq!(o.status.code(), Some(2), "{line}: {}", stderr_of(&o));
            let e = stderr_of(&o);
            assert!(e.contains(key), "error for {line:?} does not name {key}: {e}");
            assert!(!out.exists(), "a run folder was written for {line:?}");
        }
    }
    for args in [
        vec!["--scenario", "paper-77"],
        vec!["--scenario", "paper-50", "--tiles", "11x11"],
        vec!["--scenario", "paper-50", "--dump-fields", "0"],
        vec!["--scenario", "paper-50", "--steps", "10", "--dump-fields", "11"],
        vec!["--scenario", "paper-50", "--param", "p_random=2"],
    ] {
        let out = d.join("outx");
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = run_to_end(orchestrator(&a), Duration::from_secs(30));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr_of(&o));
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn refuses_to_overwrite_a_non_empty_folder() {
    let d = tmp_dir("overwrite");
    let run = d.join("run");
    let o = run_to_end(orchestrator(&["--in-process", "--steps", "5", "--out", run.to_str().unwrap()]), Duration::from_secs(30));
    assert!(o.status.success(), "{}", stderr_of(&o));
    let o = run_to_end(orchestrator(&["--in-process", "--steps", "5", "--out", run.to_str().unwrap()]), Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2), "{}", stderr_of(&o));
    assert!(stderr_of(&o).contains("--force"), "{}", stderr_of(&o));
    let o = run_to_end(orchestrator(&["--in-process", "--steps", "5", "--force", "--out", run.to_str().unwrap()]), Duration::from_secs(30));
    assert!(o.status.success(), "{}", stderr_of(&o));
    assert!(run.join("summary.json").exists() && run.join("complete.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 11, item 9: `--force` deletes only in a run folder (one with `world.json`).
#[test]
fn force_refuses_a_folder_that_is_not_a_run_folder() {
    let d = tmp_dir("force-other");
    std::fs::write(d.join("keep.txt"), "precious").unwrap();
    for sub in ["plots", "fields"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
        std::fs::write(d.join(sub).join("mine.txt"), "mine").unwrap();
    }
    let o = run_to_end(orchestrator(&["--in-process", "--steps", "5", "--force", "--out", d.to_str().unwrap()]), Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(2), "{}", stderr_of(&o));
    assert!(stderr_of(&o).contains("not a run folder"), "{}", stderr_of(&o));
    assert_eq!(std::fs::read_to_string(d.join("keep.txt")).unwrap(), "precious");
    assert_eq!(std::fs::read_to_string(d.join("plots/mine.txt")).unwrap(), "mine");
    assert_eq!(std::fs::read_to_string(d.join("fields/mine.txt")).unwrap(), "mine");
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 11, item 7: two runs started together into one new folder never mix: one writes
/// it (the very folder of a run alone), the other is refused with exit 2.
#[test]
fn two_runs_into_one_folder_never_mix() {
    let d = tmp_dir("same-out");
    let (out, reference) = (d.join("out"), d.join("reference"));
    let o = run_to_end(orchestrator(&["--in-process", "--seed", "1", "--out", reference.to_str().unwrap()]), Duration::from_secs(60));
    assert!(o.status.success(), "{}", stderr_of(&o));
    let mut g = Guard::default();
    for seed in ["1", "2"] {
        let mut c = orchestrator(&["--in-process", "--seed", seed, "--out", out.to_str().unwrap()]);
        c.stdout(Stdio::null()).stderr(Stdio::piped());
        g.spawn(c);
    }
    let codes: Vec<Option<i32>> = (0..2).map(|i| g.wait(i, Duration::from_secs(60)).expect("finished").code()).collect();
    assert!(codes.contains(&Some(0)) && codes.contains(&Some(2)), "exit codes {codes:?}");
    let loser = codes.iter().position(|c| *c == Some(2)).unwrap();
    let mut err = String::new();
    use std::io::Read;
    g.children[loser].stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(err.contains("in use by another run") || err.contains("not empty"), "{err}");
    if codes[0] == Some(0) {
        assert_same_run(&reference, &out);
    } else {
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(s["seed"], 2);
    }
    assert!(out.join("complete.json").exists() && !out.join(".swarm-lock").exists());
    drop(g);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn agents_without_an_orchestrator_exit_within_seconds() {
    let run = run_name("noorch");
    for (bin, extra) in [("place-agent", vec!["--tile", "0,0"]), ("uav-agent", vec!["--id", "0"])] {
        let mut c = Command::new(exe(bin));
        c.env("SWARM_RUN_TOKEN", TOKEN).args(["--run", &run]).args(&extra).stdout(Stdio::null()).stderr(Stdio::piped());
        let o = run_to_end(c, Duration::from_secs(20));
        assert!(!o.status.success(), "{bin} succeeded without an orchestrator");
        let e = stderr_of(&o);
        assert!(e.contains("orchestrator") && e.contains(&run), "{bin}: {e}");
        // an agent of a run nobody serves leaves no iceoryx2 file behind
        assert!(leftover_shm(&run).is_empty(), "{bin} left {:?}", leftover_shm(&run));
        // and an empty or unusable run name is refused at once
        for bad in ["", "a/b", "x y"] {
            let mut c = Command::new(exe(bin));
            c.args(["--run", bad]).args(&extra).stdout(Stdio::null()).stderr(Stdio::piped());
            let o = run_to_end(c, Duration::from_secs(20));
            assert_eq!(o.status.code(), Some(2), "{bin} --run {bad:?}: {}", stderr_of(&o));
            assert!(stderr_of(&o).contains("run name"), "{}", stderr_of(&o));
        }
    }
    msgs::ipc::remove_run_files(&run);
    let left = leftover_shm(&run);
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_place_agent_for_a_tile_outside_the_map_exits_2() {
    let run = run_name("outside");
    let d = tmp_dir("outside");
    let mut g = Guard::default();
    g.own_run(&run);
    let mut orch = orchestrator(&["--external-agents", "--run-name", &run, "--steps", "5", "--out", d.join("out").to_str().unwrap()]);
    orch.env("SWARM_RUN_TOKEN", TOKEN).stdout(Stdio::null()).stderr(Stdio::null());
    g.spawn(orch);
    let mut c = Command::new(exe("place-agent"));
    c.env("SWARM_RUN_TOKEN", TOKEN).args(["--run", &run, "--tile", "5,5"]).stdout(Stdio::null()).stderr(Stdio::piped());
    let o = run_to_end(c, Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(2), "{}", stderr_of(&o));
    assert!(stderr_of(&o).contains("5_5"), "{}", stderr_of(&o));
    let mut c = Command::new(exe("uav-agent"));
    c.env("SWARM_RUN_TOKEN", TOKEN).args(["--run", &run, "--id", "99"]).stdout(Stdio::null()).stderr(Stdio::piped());
    let o = run_to_end(c, Duration::from_secs(20));
    assert!(!o.status.success());
    assert!(stderr_of(&o).contains("99"), "{}", stderr_of(&o));
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

/// Without copies (`--no-checkpoints`) a place agent killed mid-run ends the run with an
/// error naming it, within seconds, and leaves neither processes nor shared memory behind.
#[test]
fn a_killed_place_agent_ends_the_run_with_a_clear_error() {
    let run = run_name("killplace");
    let d = tmp_dir("killplace");
    let out = d.join("out");
    let mut g =
        start_run(&run, &["--scenario", "paper-50", "--steps", "3000", "--tiles", "2x2", "--no-checkpoints", "--lookahead", "1"], &out);
    // the run has started: kill the place agent of tile 1,0
    let pid = agent_pid(&out, "tile", "1,0".into()).expect("tile 1,0 in agents.json");
    std::thread::sleep(Duration::from_millis(200));
    // SAFETY: a pid of a child of our own orchestrator child, read from its run folder.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGKILL) }, 0);
    let st = g.wait(0, Duration::from_secs(30)).expect("the orchestrator hung after a place agent died");
    assert!(!st.success());
    let o = output_of(g.children.remove(0));
    let e = stderr_of(&o);
    assert!(e.contains("place agent 1_0"), "{e}");
    // what was recorded before the failure is intact: one metrics row per recorded step
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let rows: Vec<&str> = metrics.lines().skip(1).collect();
    for (i, r) in rows.iter().enumerate() {
        assert!(r.starts_with(&format!("{},", i + 1)), "row {i}: {r}");
    }
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

/// Garbage sent to a place agent is counted and dropped; the run is unaffected.
#[test]
fn malformed_messages_are_counted_and_dropped() {
    let run = run_name("garbage");
    let d = tmp_dir("garbage");
    let (a, b) = (d.join("in"), d.join("multi"));
    let o = run_to_end(orchestrator(&["--in-process", "--steps", "400", "--out", a.to_str().unwrap()]), Duration::from_secs(60));
    assert!(o.status.success());
    let mut g = Guard::default();
    g.own_run(&run);
    let mut orch =
        orchestrator(&["--steps", "400", "--tiles", "2x2", "--lookahead", "1", "--run-name", &run, "--out", b.to_str().unwrap()]);
    orch.env("SWARM_RUN_TOKEN", TOKEN).stdout(Stdio::null()).stderr(Stdio::null());
    g.spawn(orch);
    wait_for_start(&b);
    let s = msgs::Scenario::preset("paper-50").unwrap();
    let bus = msgs::ipc::Bus::new(&run, "intruder").unwrap().with_limits(msgs::ipc::Limits::for_run(4, s.n_uavs(), 1));
    let tile = msgs::TileId::new(0, 0);
    let note = bus.notifier(&msgs::service::tile_event(tile)).unwrap();
    let mut sent = 0;
    // one client per message: a client may have only as many requests outstanding as a UAV
    // needs (a report and a query), and a burst beyond that is discarded before the server
    // sees it
    let mut clients = Vec::new();
    for bytes in [vec![0xffu8; 7], vec![9, 1, 2, 3], msgs::encode(bus.run ^ 1, &msgs::Control::Shutdown), {
        let mut v = msgs::encode(bus.run, &msgs::Control::Shutdown);
        v.push(0);
        v
    }] {
        // garbage is not a message of the endpoint's type: sent as raw bytes
        let client = bus.client(&msgs::service::tile_requests(&s, tile)).unwrap();
        if client.request_raw(&bytes).is_ok() {
            sent += 1;
        }
        msgs::ipc::notify(&note);
        clients.push(client);
    }
    assert_eq!(sent, 4);
    let st = g.wait(0, Duration::from_secs(60)).expect("run did not finish");
    drop((clients, note, bus));
    assert!(st.success());
    assert_same_run(&a, &b);
    let dropped = summary(&b)["runtime"]["dropped_messages"].as_u64().unwrap();
    assert!(dropped >= 4, "dropped {dropped}");
    drop(g);
    let left = leftover_shm(&run);
    assert!(left.is_empty(), "left behind: {left:?}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A place agent that stops answering (SIGSTOP: alive, connected, silent) makes its UAVs'
/// queries time out; the run ends with an error that says so instead of hanging.
#[test]
fn a_silent_place_agent_makes_the_run_fail_not_hang() {
    let run = run_name("silent");
    let d = tmp_dir("silent");
    let out = d.join("out");
    let mut g = start_run(
        &run,
        &["--scenario", "paper-50", "--steps", "3000", "--tiles", "2x2", "--lookahead", "1", "--stall-timeout-s", "8"],
        &out,
    );
    let pid = agent_pid(&out, "tile", "0,0".into()).expect("tile 0,0 in agents.json");
    std::thread::sleep(Duration::from_millis(100));
    // SAFETY: a pid of a child of our own orchestrator child, read from its run folder.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGSTOP) }, 0);
    let st = g.wait(0, Duration::from_secs(60)).expect("the run hung behind a silent place agent");
    assert!(!st.success());
    let o = output_of(g.children.remove(0));
    let e = stderr_of(&o);
    assert!(e.contains("did not answer") || e.contains("no progress"), "{e}");
    // the stopped agent cannot notice anything: end it ourselves
    // SAFETY: the pid we stopped above.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}

/// The orchestrator killed with SIGKILL: every agent notices and exits within 5 seconds,
/// and once the run's files are removed (as run.sh does) a new run starts cleanly.
#[test]
fn a_killed_orchestrator_takes_every_agent_down() {
    killed_orchestrator_takes_every_agent_down("killorch", &[], 12);
}

/// The same over two hosts: the gateways, which carry each host's traffic, go down with the
/// agents (they watch the orchestrator by a pidfd too).
#[test]
fn a_killed_orchestrator_takes_the_gateways_down_too() {
    killed_orchestrator_takes_every_agent_down("killorchhosts", &["--hosts", "2"], 14);
}

/// SIGKILL the orchestrator of a paper-50 run on 2x2 tiles (with `extra` options) once its
/// `agents` agents are listed; every one of them must be gone within 5 s.
fn killed_orchestrator_takes_every_agent_down(test: &str, extra: &[&str], agents: usize) {
    let run = run_name(test);
    let d = tmp_dir(test);
    let out = d.join("out");
    let mut g = Guard::default();
    g.own_run(&run);
    let mut args = vec!["--scenario", "paper-50", "--steps", "3000", "--tiles", "2x2", "--run-name", &run, "--out", out.to_str().unwrap()];
    args.extend(extra);
    let mut orch = orchestrator(&args);
    orch.env("SWARM_RUN_TOKEN", TOKEN).stdout(Stdio::null()).stderr(Stdio::null());
    g.spawn(orch);
    let t = Instant::now();
    let pids: Vec<i32> = loop {
        if let Ok(b) = std::fs::read(out.join("agents.json")) {
            let v: serde_json::Value = serde_json::from_slice(&b).unwrap();
            break v["agents"].as_array().unwrap().iter().map(|a| a["pid"].as_u64().unwrap() as i32).collect();
        }
        assert!(t.elapsed() < Duration::from_secs(30), "the run never started");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(pids.len(), agents);
    std::thread::sleep(Duration::from_millis(200));
    let _ = g.children[0].kill();
    let _ = g.children[0].wait();
    let killed = Instant::now();
    let our_agent = |pid: i32| {
        std::fs::read_link(format!("/proc/{pid}/exe"))
            .is_ok_and(|e| e.ends_with("place-agent") || e.ends_with("uav-agent") || e.ends_with("gateway"))
            && !std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default().contains(") Z")
    };
    while pids.iter().any(|&p| our_agent(p)) {
        let left: Vec<i32> = pids.iter().copied().filter(|&p| our_agent(p)).collect();
        assert!(killed.elapsed() < Duration::from_secs(5), "agents {left:?} outlived their orchestrator by 5 s");
        std::thread::sleep(Duration::from_millis(50));
    }
    // what a killed run leaves, the launch script removes; then the same name runs cleanly
    msgs::ipc::remove_run_files(&run);
    let mut args = vec!["--steps", "50", "--tiles", "2x2", "--run-name", &run, "--force", "--out", out.to_str().unwrap()];
    args.extend(extra);
    let o = run_to_end(orchestrator(&args), Duration::from_secs(60));
    assert!(o.status.success(), "{}", stderr_of(&o));
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}
