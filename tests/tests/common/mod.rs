//! Shared harness of the integration tests: the agent binaries, unique run names, a guard
//! that kills every process a test started, and run-folder comparison.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The folder holding `orchestrator`, `place-agent`, `uav-agent` and `gateway` of this build profile,
/// built once per test binary if they are missing.
/// The run token a test hands to an orchestrator started with `--external-agents` and to the
/// agents it starts itself (`SWARM_RUN_TOKEN`): without it their hellos would be ignored.
pub const TOKEN: &str = "4242";

/// `SWARM_TEST_BIN_DIR`, when set, names another folder holding the four binaries (an
/// installed or an older build, to run the tests against it); nothing is built then.
pub fn bin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(d) = std::env::var_os("SWARM_TEST_BIN_DIR") {
            return PathBuf::from(d);
        }
        let exe = std::env::current_exe().expect("test executable");
        let dir = exe.parent().and_then(Path::parent).expect("target/<profile>").to_path_buf();
        let release = dir.ends_with("release");
        let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        cmd.args(["build", "-q", "-p", "orchestrator", "-p", "place-agent", "-p", "uav-agent", "-p", "gateway"]);
        if release {
            cmd.arg("--release");
        }
        let st = cmd.current_dir(env!("CARGO_MANIFEST_DIR")).status().expect("running cargo build");
        assert!(st.success(), "building the agent binaries failed");
        dir
    })
}

pub fn exe(name: &str) -> PathBuf {
    bin_dir().join(name)
}

/// A run name no other test or run uses.
pub fn run_name(test: &str) -> String {
    format!("t{}_{}", std::process::id(), test)
}

pub fn tmp_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarm-tests-{}-{}", std::process::id(), test));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills (SIGKILL) and reaps every child it holds when dropped, also when a test fails.
#[derive(Default)]
pub struct Guard {
    pub children: Vec<Child>,
    pub runs: Vec<String>,
}

impl Guard {
    pub fn spawn(&mut self, mut cmd: Command) -> u32 {
        let c = cmd.stdin(Stdio::null()).spawn().expect("spawn");
        let pid = c.id();
        self.children.push(c);
        pid
    }

    /// Wait for child `i` up to `timeout`; None if it is still running.
    pub fn wait(&mut self, i: usize, timeout: Duration) -> Option<std::process::ExitStatus> {
        let end = Instant::now() + timeout;
        loop {
            if let Ok(Some(st)) = self.children[i].try_wait() {
                return Some(st);
            }
            if Instant::now() > end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Also remove this run's iceoryx2 files on drop (after every child is dead).
    pub fn own_run(&mut self, run: &str) {
        self.runs.push(run.to_string());
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        let mut killed = false;
        for c in &mut self.children {
            if let Ok(None) = c.try_wait() {
                killed = true;
            }
            let _ = c.kill();
            let _ = c.wait();
        }
        if killed && !self.runs.is_empty() {
            // Agents of a killed orchestrator notice within a second and exit; only then
            // may the run's files go.
            std::thread::sleep(Duration::from_millis(1500));
        }
        for r in &self.runs {
            msgs::ipc::remove_run_files(r);
        }
    }
}

/// The iceoryx2 files of run `run` still in `/dev/shm` or under this user's iceoryx2 roots.
pub fn leftover_shm(run: &str) -> Vec<String> {
    let prefix = msgs::service::iox_prefix(run);
    let mut left = Vec::new();
    let mut dirs = vec![PathBuf::from("/dev/shm"), PathBuf::from(msgs::ipc::user_dir())];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_dir() && e.path().starts_with(msgs::ipc::user_dir()) {
                dirs.push(e.path());
            }
            if name.starts_with(&prefix) {
                left.push(e.path().display().to_string());
            }
        }
    }
    left
}

pub fn orchestrator(args: &[&str]) -> Command {
    let mut c = Command::new(exe("orchestrator"));
    c.arg("run").args(args).arg("--quiet").arg("--bin-dir").arg(bin_dir());
    c
}

/// Run a command to the end with a generous deadline (the guard kills it otherwise).
pub fn run_to_end(cmd: Command, deadline: Duration) -> Output {
    let mut g = Guard::default();
    let mut cmd = cmd;
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    g.spawn(cmd);
    let st = g.wait(0, deadline);
    assert!(st.is_some(), "command did not finish within {deadline:?}");
    output_of(g.children.remove(0))
}

/// Run folders `a` and `b` hold the same run (`orchestrator::analysis::equal::differences`:
/// every file byte for byte except `agents.json`, the `runtime` object of `summary.json` and
/// the fault events of `events.jsonl` and `view.html`). Returns the number of files compared.
pub fn assert_same_run(a: &Path, b: &Path) -> usize {
    let d = orchestrator::analysis::equal::differences(a, b).expect("both run folders readable");
    assert!(d.is_empty(), "{} and {} differ in {d:?}", a.display(), b.display());
    orchestrator::analysis::equal::compared(a).expect("run folder readable")
}

/// Start a multi-process `orchestrator run ARGS --run-name RUN --out OUT` (its stderr piped)
/// under a guard that owns the run, and wait until the run has started.
pub fn start_run(run: &str, args: &[&str], out: &Path) -> Guard {
    let mut g = Guard::default();
    g.own_run(run);
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["--run-name", run, "--out", out.to_str().expect("utf-8 path")]);
    let mut orch = orchestrator(&a);
    orch.stdout(Stdio::null()).stderr(Stdio::piped());
    g.spawn(orch);
    wait_for_start(out);
    g
}

/// Wait until the run writing `dir` has started (its agents.json lists the agents); panics
/// after 30 s.
pub fn wait_for_start(dir: &Path) {
    let t = Instant::now();
    let listed = || {
        std::fs::read(dir.join("agents.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .is_some_and(|v| v["agents"].is_array())
    };
    while !listed() {
        assert!(t.elapsed() < Duration::from_secs(30), "the run never started");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The pid of an agent (`"tile"` = "TX,TY" or `"id"` = K) from a run folder's agents.json.
pub fn agent_pid(dir: &Path, key: &str, value: serde_json::Value) -> Option<i32> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("agents.json")).ok()?).ok()?;
    v["agents"].as_array()?.iter().find(|a| a[key] == value).and_then(|a| a["pid"].as_u64()).map(|p| p as i32)
}

/// The pid of the place agent of `tile` ("TX,TY") if agents.json lists it and it is running
/// the place-agent binary (not a pid reused since).
pub fn place_pid(dir: &Path, tile: &str) -> Option<i32> {
    let pid = agent_pid(dir, "tile", tile.into())?;
    let exe = std::fs::read_link(format!("/proc/{pid}/exe")).ok()?;
    exe.ends_with("place-agent").then_some(pid)
}

/// The fault events of a run folder.
pub fn fault_events(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter(|l| l.contains("\"event\":\"agent_"))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Wait for the run started by `start_run` (child 0 of `g`) writing `dir`; if it does not end
/// within `deadline`, panic saying how far it got and what it printed (the guard then kills
/// every process).
pub fn wait_run(g: &mut Guard, dir: &Path, deadline: Duration, what: &str) -> std::process::ExitStatus {
    if let Some(st) = g.wait(0, deadline) {
        return st;
    }
    let recorded = std::fs::read_to_string(dir.join("metrics.csv")).map(|m| m.lines().count().saturating_sub(1)).unwrap_or(0);
    let _ = g.children[0].kill();
    let _ = g.children[0].wait();
    // Its agents inherited the pipe; a wedged one may hold it open, so read for a while only.
    let err = g.children[0].stderr.take().map(|e| read_for(e, Duration::from_secs(10))).unwrap_or_default();
    let tail: Vec<&str> = err.lines().rev().take(30).collect();
    panic!(
        "{what}: the run did not finish within {deadline:?}; {recorded} steps recorded; load {}; its last output:\n{}",
        std::fs::read_to_string("/proc/loadavg").unwrap_or_default().trim(),
        tail.into_iter().rev().collect::<Vec<_>>().join("\n")
    );
}

/// A thread that reads `pipe` to its end and hands over what it reads.
fn drain(mut pipe: impl std::io::Read + Send + 'static) -> std::sync::mpsc::Receiver<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut chunk = [0u8; 4096];
        while let Ok(n) = pipe.read(&mut chunk) {
            if n == 0 || tx.send(chunk[..n].to_vec()).is_err() {
                break;
            }
        }
    });
    rx
}

/// What a [`drain`] yields until the pipe's end or `end`, whichever comes first (a process
/// that still holds the pipe open leaves its reading thread behind, never the test).
fn collect(rx: std::sync::mpsc::Receiver<Vec<u8>>, end: Instant) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        match rx.recv_timeout(left) {
            Ok(bytes) => out.extend(bytes),
            Err(_) => break,
        }
    }
    out
}

/// What `pipe` yields until its end, for at most `deadline`.
pub fn read_for(pipe: impl std::io::Read + Send + 'static, deadline: Duration) -> String {
    String::from_utf8_lossy(&collect(drain(pipe), Instant::now() + deadline)).into_owned()
}

/// The status and output of a child that has ended (or is about to). Its pipes are read for
/// at most 30 s: an agent it started inherited them, and one that outlives it would
/// otherwise hang the test for as long as it lives.
pub fn output_of(mut child: Child) -> Output {
    let (out, err) = (child.stdout.take().map(drain), child.stderr.take().map(drain));
    let status = child.wait().expect("wait");
    let end = Instant::now() + Duration::from_secs(30);
    Output { status, stdout: out.map(|r| collect(r, end)).unwrap_or_default(), stderr: err.map(|r| collect(r, end)).unwrap_or_default() }
}

pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).expect("summary.json")).unwrap()
}

/// The in-process run of `args` into `out`; panics with its stderr if it fails.
pub fn in_process_run(args: &[&str], out: &Path) {
    let mut a = args.to_vec();
    a.extend(["--in-process", "--out", out.to_str().expect("utf-8 path")]);
    let o = run_to_end(orchestrator(&a), Duration::from_secs(180));
    assert!(o.status.success(), "in-process run failed: {}", String::from_utf8_lossy(&o.stderr));
}

/// Steps recorded so far in run folder `dir`.
pub fn recorded(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("metrics.csv")).map(|m| m.lines().count().saturating_sub(1)).unwrap_or(0)
}
