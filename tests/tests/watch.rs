//! `orchestrator watch`: the live endpoint during a real multi-process run delivers the
//! recorded steps in order, answers bad requests with clear errors, ends with the run; and a
//! watcher killed mid-run leaves the run folder identical to the in-process run.

use crate::common::*;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

const STEPS: &str = "2000";

/// Start `orchestrator watch RUN --port 0` under `g`; returns its child index.
fn start_watcher(g: &mut Guard, run: &str) -> usize {
    let mut c = Command::new(exe("orchestrator"));
    c.args(["watch", run, "--port", "0", "--wait-s", "60"]).stdout(Stdio::piped()).stderr(Stdio::inherit());
    g.spawn(c);
    g.children.len() - 1
}

/// The port the watcher prints once it serves (`watching RUN at http://127.0.0.1:PORT/`).
fn watcher_port(g: &mut Guard, i: usize) -> u16 {
    let out = g.children[i].stdout.take().expect("piped stdout");
    let mut line = String::new();
    BufReader::new(out).read_line(&mut line).unwrap();
    let port = line.trim().rsplit(':').next().and_then(|p| p.trim_end_matches('/').parse().ok());
    port.unwrap_or_else(|| panic!("the watcher printed `{}` instead of its address", line.trim()))
}

/// One HTTP/1.0 request; the status code and the body (read to the end).
fn http(port: u16, method: &str, path: &str) -> (u16, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    write!(s, "{method} {path} HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    let mut r = String::new();
    s.read_to_string(&mut r).unwrap();
    let status = r.split_whitespace().nth(1).and_then(|c| c.parse().ok()).unwrap_or_else(|| panic!("no status line in `{r}`"));
    let body = r.split_once("\r\n\r\n").map(|x| x.1.to_string()).unwrap_or_default();
    (status, body)
}

/// The server-sent events of a body: `(event, data)`.
fn sse(body: &str) -> Vec<(String, String)> {
    let mut v = Vec::new();
    let (mut ev, mut data) = (String::new(), String::new());
    for l in body.lines() {
        if let Some(e) = l.strip_prefix("event: ") {
            ev = e.to_string();
        } else if let Some(d) = l.strip_prefix("data: ") {
            data = d.to_string();
        } else if l.is_empty() && !ev.is_empty() {
            v.push((std::mem::take(&mut ev), std::mem::take(&mut data)));
        }
    }
    v
}

/// `[uav, x, y]` of every row of `step` in trajectories.csv.
fn rows_at(dir: &Path, step: u64) -> Vec<[f64; 3]> {
    std::fs::read_to_string(dir.join("trajectories.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[0].parse::<u64>().unwrap() == step)
        .map(|f| [f[1].parse().unwrap(), f[2].parse().unwrap(), f[3].parse().unwrap()])
        .collect()
}

#[test]
fn the_live_endpoint_streams_the_steps_in_order_during_a_multi_process_run() {
    let run = run_name("watch_order");
    let out = tmp_dir("watch_order").join("run");
    let mut g = Guard::default();
    g.own_run(&run);
    let w = start_watcher(&mut g, &run);
    let mut orch =
        orchestrator(&["--scenario", "paper-50", "--steps", STEPS, "--tiles", "2x2", "--run-name", &run, "--out", out.to_str().unwrap()]);
    orch.stdout(Stdio::null());
    g.spawn(orch);
    let o = g.children.len() - 1;
    let port = watcher_port(&mut g, w);
    let reader = std::thread::spawn(move || http(port, "GET", "/events?fields=2"));

    let (st, page) = http(port, "GET", "/");
    assert_eq!(st, 200);
    assert!(page.contains("\"live\":true") && page.contains("id=\"run-data\""), "the live page is not the view page");
    let (st, body) = http(port, "GET", "/nope");
    assert!(st == 404 && body.contains("/nope"), "{st} {body}");
    let (st, body) = http(port, "GET", "/events?fields=abc");
    assert!(st == 400 && body.contains("fields=abc"), "{st} {body}");
    let (st, body) = http(port, "GET", "/events?step=3");
    assert!(st == 400 && body.contains("`step`"), "{st} {body}");
    let (st, body) = http(port, "POST", "/");
    assert!(st == 405 && body.contains("GET"), "{st} {body}");

    let (st, body) = reader.join().unwrap();
    assert_eq!(st, 200);
    let st = g.wait(o, Duration::from_secs(180)).expect("the watched run did not finish within 180 s");
    assert!(st.success(), "the run failed: {st}");
    let ended = g.wait(w, Duration::from_secs(20));
    assert!(ended.is_some_and(|s| s.success()), "the watcher did not exit cleanly after the run: {ended:?}");

    let events = sse(&body);
    let steps: Vec<u64> = events
        .iter()
        .filter(|(e, _)| e == "step")
        .map(|(_, d)| serde_json::from_str::<serde_json::Value>(d).unwrap()["step"].as_u64().unwrap())
        .collect();
    assert!(!steps.is_empty(), "no step frames");
    assert!(steps.windows(2).all(|w| w[0] < w[1]), "frames out of step order");
    assert_eq!(*steps.last().unwrap(), STEPS.parse::<u64>().unwrap(), "the last frame is not the last step");
    eprintln!("{} of {STEPS} step frames received, first {}", steps.len(), steps[0]);
    assert_eq!(events.last().map(|e| e.0.as_str()), Some("end"), "the stream does not end with `end`");
    // A frame holds what the run folder records for its step.
    let (_, d) = events.iter().find(|(e, _)| e == "step").unwrap();
    let f: serde_json::Value = serde_json::from_str(d).unwrap();
    let t = f["step"].as_u64().unwrap();
    let moves: Vec<[f64; 3]> =
        f["moves"].as_array().unwrap().iter().map(|m| [m[0].as_f64().unwrap(), m[1].as_f64().unwrap(), m[2].as_f64().unwrap()]).collect();
    assert_eq!(moves, rows_at(&out, t), "the frame of step {t} differs from trajectories.csv");
    let health = events.iter().rev().find(|(e, _)| e == "health").expect("a health message");
    let h: serde_json::Value = serde_json::from_str(&health.1).unwrap();
    assert_eq!(h["agents"].as_array().unwrap().len(), 4 + 8, "{h}");
    assert!(h["agents"].as_array().unwrap().iter().all(|a| a[1] == "alive"), "{h}");
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "iceoryx2 files left: {:?}", leftover_shm(&run));
}

#[test]
fn killing_the_watcher_mid_run_leaves_the_run_folder_identical_to_the_in_process_run() {
    let run = run_name("watch_kill");
    let base = tmp_dir("watch_kill");
    let (multi, single) = (base.join("multi"), base.join("single"));
    let mut g = Guard::default();
    g.own_run(&run);
    let w = start_watcher(&mut g, &run);
    let mut orch =
        orchestrator(&["--scenario", "paper-50", "--steps", STEPS, "--tiles", "2x2", "--run-name", &run, "--out", multi.to_str().unwrap()]);
    orch.stdout(Stdio::null()).stderr(Stdio::null());
    g.spawn(orch);
    let port = watcher_port(&mut g, w);
    // A browser reads a few frames, then the watcher dies under it (SIGKILL).
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(s, "GET /events?fields=4 HTTP/1.0\r\n\r\n").unwrap();
    let mut r = BufReader::new(s);
    let mut frames = 0;
    let mut line = String::new();
    while frames < 20 && r.read_line(&mut line).unwrap() > 0 {
        frames += line.starts_with("event: step") as usize;
        line.clear();
    }
    assert_eq!(frames, 20);
    g.children[w].kill().unwrap();
    let _ = g.children[w].wait();
    let recorded = std::fs::read_to_string(multi.join("metrics.csv")).map(|m| m.lines().count()).unwrap_or(0);
    let st = g.wait(1, Duration::from_secs(180)).expect("the run did not finish within 180 s after the watcher was killed");
    assert!(st.success(), "the run failed after its watcher was killed (at about step {recorded}): {st}");
    assert!(recorded < STEPS.parse::<usize>().unwrap(), "the watcher was killed only after the run ended");
    let o = run_to_end(
        {
            let mut c = Command::new(exe("orchestrator"));
            c.args(["run", "--in-process", "--quiet", "--scenario", "paper-50", "--steps", STEPS, "--out"]).arg(&single);
            c
        },
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let n = assert_same_run(&multi, &single);
    assert!(n >= 8, "only {n} files compared");
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "iceoryx2 files left: {:?}", leftover_shm(&run));
}

/// `orchestrator CMD ARGS` (not `run`), its output.
fn orch(args: &[&str]) -> std::process::Output {
    Command::new(exe("orchestrator")).args(args).output().expect("running the orchestrator")
}

/// Issue 34: `orchestrator ps` lists a live run (name, pid, scenario, step, out folder), and
/// `orchestrator stop NAME` ends it cleanly: the run exits as after Ctrl-C, its folder holds
/// whole steps, `ps` no longer lists it and nothing of it is left in /dev/shm. A name that is
/// no live run is bad input.
#[test]
fn ps_lists_a_live_run_and_stop_ends_it() {
    let run = run_name("psstop");
    let out = tmp_dir("psstop");
    let mut g = start_run(&run, &["--scenario", "paper-50", "--tiles", "2x2", "--steps", "200000"], &out);
    let listed = || {
        let o = orch(&["ps"]);
        assert!(o.status.success(), "ps failed: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).lines().find(|l| l.split_whitespace().next() == Some(run.as_str())).map(str::to_string)
    };
    let t = std::time::Instant::now();
    let line = loop {
        if let Some(l) = listed() {
            if recorded(&out) > 0 {
                break l;
            }
        }
        assert!(t.elapsed() < Duration::from_secs(30), "ps never listed run {run}");
        std::thread::sleep(Duration::from_millis(50));
    };
    let pid = g.children[0].id().to_string();
    assert!(line.split_whitespace().nth(1) == Some(pid.as_str()), "ps: `{line}` does not name pid {pid}");
    assert!(line.contains("paper-50") && line.contains("/200000") && line.contains(out.to_str().unwrap()), "ps: `{line}`");

    let o = orch(&["stop", &run]);
    assert!(o.status.success(), "stop failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&run), "{}", String::from_utf8_lossy(&o.stdout));
    let st = g.wait(0, Duration::from_secs(30)).expect("the run ended after stop");
    assert!(!st.success(), "a stopped run is not a finished one: {st}");
    assert!(listed().is_none(), "ps still lists the stopped run");
    assert!(!out.join("complete.json").exists());
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert!(metrics.ends_with('\n') && metrics.lines().count() > 1, "metrics.csv of a stopped run holds whole steps");
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));

    let o = orch(&["stop", &run]);
    assert_eq!(o.status.code(), Some(2), "stop of no live run: {}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains(&run));
    let _ = std::fs::remove_dir_all(&out);
}

/// The real iceoryx2 CLI (`cargo install iceoryx2-cli`), if it is on the PATH: its
/// `iox2-service` and `iox2-node` binaries.
fn iox2_cli() -> Option<(std::path::PathBuf, std::path::PathBuf)> {
    let find = |name: &str| std::env::split_paths(&std::env::var_os("PATH")?).map(|d| d.join(name)).find(|p| p.is_file());
    Some((find("iox2-service")?, find("iox2-node")?))
}

/// Issue 34: `orchestrator iox2-config RUN --write DIR` lets iceoryx2's own tools see a live
/// run: `iox2 service list` run in DIR lists the run's services, `iox2 node list` its
/// orchestrator. Where the CLI is not installed the test says so and checks the
/// configuration's prefix and root path only (`.ci/run` installs the CLI).
#[test]
fn the_iceoryx2_cli_sees_a_live_run_through_iox2_config() {
    let run = run_name("iox2cli");
    let out = tmp_dir("iox2cli");
    let cfg_dir = out.join("iox2");
    let o = orch(&["iox2-config", &run, "--write", cfg_dir.to_str().unwrap()]);
    assert!(o.status.success(), "iox2-config failed: {}", String::from_utf8_lossy(&o.stderr));
    let toml = std::fs::read_to_string(cfg_dir.join("config/iceoryx2.toml")).unwrap();
    let (prefix, root) = msgs::ipc::namespace(&run, 0);
    assert!(toml.contains(&format!("prefix = \"{prefix}\"")) && toml.contains(&format!("root-path = \"{root}\"")), "{toml}");
    let o = orch(&["iox2-config", "bad name!"]);
    assert_eq!(o.status.code(), Some(2));
    let Some((service, node)) = iox2_cli() else {
        eprintln!("iceoryx2-cli is not installed (no iox2-service on the PATH): only the configuration was checked");
        return;
    };
    let g = start_run(&run, &["--scenario", "paper-50", "--tiles", "2x2", "--steps", "200000"], &out.join("run"));
    while recorded(&out.join("run")) == 0 {
        std::thread::sleep(Duration::from_millis(20));
    }
    let list = Command::new(&service).arg("list").current_dir(&cfg_dir).output().unwrap();
    let list = String::from_utf8_lossy(&list.stdout).into_owned();
    for s in ["swarm/view", "swarm/reports", "swarm/tile/1_1/neighbours", "swarm/uav/7"] {
        assert!(list.contains(&format!("(\"{s}\")")), "iox2 service list does not show {s}:\n{list}");
    }
    let nodes = Command::new(&node).arg("list").current_dir(&cfg_dir).output().unwrap();
    let nodes = String::from_utf8_lossy(&nodes.stdout).into_owned();
    assert!(nodes.contains("\"orchestrator\"") && nodes.contains("\"place-1_0\"") && nodes.contains("Alive"), "iox2 node list:\n{nodes}");
    drop(g);
    let _ = std::fs::remove_dir_all(&out);
}
