//! Runs over several hosts: each host its own iceoryx2 namespace, bridged by one Zenoh
//! gateway per host. The run folder is the in-process one (the equivalence rule), also with
//! gateways killed mid-run, and also in real network namespaces (`run-hosts.sh`).

use crate::common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The in-process run of `args` into `<dir>/in`.
fn reference(dir: &Path, args: &[&str]) -> PathBuf {
    let a = dir.join("in");
    let mut v = args.to_vec();
    v.extend(["--in-process", "--out", a.to_str().unwrap()]);
    let o = run_to_end(orchestrator(&v), Duration::from_secs(120));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    a
}

/// The pid of host `h`'s gateway, from agents.json.
fn gateway_pid(dir: &Path, h: u64) -> Option<i32> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("agents.json")).ok()?).ok()?;
    v["agents"].as_array()?.iter().find(|a| a["kind"] == "gateway" && a["id"] == h).and_then(|a| a["pid"].as_u64()).map(|p| p as i32)
}

fn hosts_figures(dir: &Path, hosts: u64) {
    let s = summary(dir);
    let h = &s["runtime"]["hosts"];
    assert_eq!(h["hosts"], hosts, "{h}");
    for k in ["batches_per_step", "bytes_per_step", "frames_per_step", "hop_latency_us"] {
        assert!(h[k].as_f64().is_some_and(|v| v > 0.0), "{k} in {h}");
    }
    // every process of the run: a gateway per host beside the tiles and UAVs
    let gateways = s["runtime"]["agents"].as_array().unwrap().iter().filter(|a| a["role"].as_str().unwrap().starts_with("gateway")).count();
    assert_eq!(gateways as u64, hosts);
}

fn over_hosts(test: &str, scenario: &str, steps: &str, tiles: &str, hosts: &str) {
    let d = tmp_dir(test);
    let args = ["--scenario", scenario, "--steps", steps, "--dump-fields", "1,100,300"];
    let a = reference(&d, &args);
    let b = d.join("multi");
    let run = run_name(test);
    let mut v = args.to_vec();
    v.extend(["--tiles", tiles, "--hosts", hosts]);
    let mut g = start_run(&run, &v, &b);
    let st = wait_run(&mut g, &b, Duration::from_secs(240), test);
    assert!(st.success(), "the run over {hosts} hosts failed");
    assert_same_run(&a, &b);
    hosts_figures(&b, hosts.parse().unwrap());
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "iceoryx2 files left: {:?}", leftover_shm(&run));
}

#[test]
fn two_hosts_write_the_in_process_folder() {
    // UAVs roam across the host border: queries, reports, exchanges and wake-ups all cross
    over_hosts("two_hosts", "paper-100", "300", "4x4", "2");
}

#[test]
fn navigation_crosses_hosts_too() {
    // the leader's beacons and its event go to followers on the other hosts
    over_hosts("nav_hosts", "nav-100", "300", "4x2", "4");
}

#[test]
fn killed_gateways_are_replaced_and_the_folder_stays_the_same() {
    let test = "gateway_kills";
    let d = tmp_dir(test);
    let args = ["--scenario", "paper-100", "--steps", "1200", "--dump-fields", "600,1200"];
    let a = reference(&d, &args);
    let b = d.join("multi");
    let run = run_name(test);
    let mut v = args.to_vec();
    v.extend(["--tiles", "4x4", "--hosts", "4"]);
    let mut g = start_run(&run, &v, &b);
    // host 1's gateway, then host 0's (the Zenoh router every other gateway reconnects to),
    // then host 3's, each once the run is well past the last kill
    for (h, at) in [(1u64, 200usize), (0, 500), (3, 800)] {
        let t = Instant::now();
        while recorded(&b) < at {
            assert!(t.elapsed() < Duration::from_secs(120), "stuck at {} steps before killing gateway {h}", recorded(&b));
            std::thread::sleep(Duration::from_millis(20));
        }
        let pid = gateway_pid(&b, h).expect("gateway listed");
        let exe = std::fs::read_link(format!("/proc/{pid}/exe")).expect("gateway alive");
        assert!(exe.ends_with("gateway"), "pid {pid} is {exe:?}");
        // SAFETY: the pid of a gateway our own orchestrator child started, checked above.
        unsafe { libc::kill(pid, libc::SIGKILL) };
    }
    let st = wait_run(&mut g, &b, Duration::from_secs(240), "after the gateway kills");
    assert!(st.success());
    let faults = fault_events(&b);
    let restarted: Vec<&str> = faults.iter().filter(|e| e["event"] == "agent_restarted").map(|e| e["agent"].as_str().unwrap()).collect();
    assert_eq!(restarted, vec!["gateway 1", "gateway 0", "gateway 3"], "{faults:?}");
    assert_same_run(&a, &b);
    drop(g);
    assert!(leftover_shm(&run).is_empty());
}

/// `ip netns` needs root and iproute2; CI has both.
fn can_make_namespaces() -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    root && Command::new("ip").arg("netns").arg("list").stdout(Stdio::null()).status().is_ok_and(|s| s.success())
}

#[test]
fn run_hosts_script_runs_in_network_namespaces_and_removes_them() {
    if !can_make_namespaces() {
        eprintln!("skipped: network namespaces need root and iproute2");
        return;
    }
    let test = "run_hosts";
    let d = tmp_dir(test);
    let args = ["--scenario", "paper-50", "--steps", "300", "--dump-fields", "1,100,300"];
    let a = reference(&d, &args);
    let b = d.join("multi");
    let run = run_name(test);
    let mut g = Guard::default();
    g.own_run(&run);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch-scripts/run-hosts.sh");
    let mut cmd = Command::new(script);
    cmd.args(["--hosts", "2"]).args(args).args(["--run-name", &run, "--out", b.to_str().unwrap(), "--quiet"]);
    cmd.env("SWARM_BIN", bin_dir()).stdout(Stdio::piped()).stderr(Stdio::piped());
    let pid = g.spawn(cmd);
    let st = g.wait(0, Duration::from_secs(240)).expect("run-hosts.sh did not finish");
    let out = output_of(g.children.remove(0));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(st.success(), "run-hosts.sh failed: {text}");
    // the namespaces were real: the gateways listened on their veth addresses
    assert!(text.contains(&format!("namespaces sw{pid}h0..sw{pid}h1")), "{text}");
    assert_same_run(&a, &b);
    hosts_figures(&b, 2);
    let left = Command::new("ip").args(["netns", "list"]).output().unwrap();
    let left = String::from_utf8_lossy(&left.stdout);
    assert!(!left.contains(&format!("sw{pid}h")), "namespaces left: {left}");
    let links = Command::new("ip").args(["link"]).output().unwrap();
    assert!(!String::from_utf8_lossy(&links.stdout).contains(&format!("sw{pid}br")), "the bridge is left");
    drop(g);
    assert!(leftover_shm(&run).is_empty());
}
