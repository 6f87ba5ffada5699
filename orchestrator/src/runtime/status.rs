//! What a live multi-process run says about itself, for `orchestrator ps` and
//! `orchestrator stop NAME`: its orchestrator rewrites `locks/<run>.status` in this user's
//! folder of runs (`msgs::ipc::status_path`) about twice a second, and removes it when it
//! ends. A file whose orchestrator is gone (SIGKILLed) is stale: `ps` leaves it out and
//! removes it.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The least time between two writes of the status file.
pub const WRITE_EVERY: Duration = Duration::from_millis(500);

/// One live run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunStatus {
    pub run: String,
    /// The orchestrator's pid.
    pub pid: u32,
    pub scenario: String,
    pub seed: u64,
    /// The run folder, absolute.
    pub out: String,
    pub hosts: u16,
    pub tiles: String,
    /// The last recorded step, of `steps`.
    pub step: u32,
    pub steps: u32,
    /// Recorded steps per second over the last second or so.
    pub steps_per_s: f64,
}

/// The orchestrator's side: writes its run's status, removes it on drop.
pub struct StatusFile {
    path: Option<PathBuf>,
    status: RunStatus,
    written: Option<Instant>,
    pace: Pace,
}

/// Recorded steps per second over about the last second: from the newest step recorded at
/// least [`Pace::SPAN`] ago to now, so that a burst of steps merged at once reads as the
/// run's pace and a stall reads as a falling one.
#[derive(Debug, Default, Clone)]
pub struct Pace {
    seen: std::collections::VecDeque<(Instant, u32)>,
}

impl Pace {
    pub const SPAN: Duration = Duration::from_secs(1);

    /// Step `step` is the last recorded at `now`; the pace.
    pub fn at(&mut self, now: Instant, step: u32) -> f64 {
        if self.seen.back().is_none_or(|b| b.1 != step) {
            self.seen.push_back((now, step));
        }
        // keep one entry at least SPAN old: the base
        while self.seen.len() > 1 && now.duration_since(self.seen[1].0) >= Self::SPAN {
            self.seen.pop_front();
        }
        match (self.seen.front(), self.seen.back()) {
            (Some(a), Some(b)) if now > a.0 && b.1 > a.1 => f64::from(b.1 - a.1) / now.duration_since(a.0).as_secs_f64(),
            _ => 0.0,
        }
    }
}

impl StatusFile {
    /// The status file of the run `o` describes (none if this user's folder cannot be made:
    /// the run goes on, only `ps` does not see it).
    pub fn new(o: &crate::runtime::config::RunOptions) -> StatusFile {
        let out = std::fs::canonicalize(&o.out).unwrap_or_else(|_| o.out.clone()).display().to_string();
        let status = RunStatus {
            run: o.namespace.name().to_string(),
            pid: std::process::id(),
            scenario: o.scenario.name.clone(),
            seed: o.scenario.seed,
            out,
            hosts: o.multi.hosts.hosts,
            tiles: format!("{}x{}", o.tiles_spec.0, o.tiles_spec.1),
            step: 0,
            steps: o.steps,
            steps_per_s: 0.0,
        };
        let path = msgs::ipc::status_path(o.namespace.name()).ok();
        let mut f = StatusFile { path, status, written: None, pace: Pace::default() };
        f.write();
        f
    }

    /// The run has recorded `step`: rewrite the file if it is due.
    pub fn update(&mut self, step: u32) {
        let now = Instant::now();
        let pace = self.pace.at(now, step);
        if self.written.is_some_and(|w| now.duration_since(w) < WRITE_EVERY) {
            return;
        }
        self.status.step = step;
        self.status.steps_per_s = pace;
        self.write();
    }

    fn write(&mut self) {
        self.written = Some(Instant::now());
        let Some(p) = &self.path else { return };
        let text = serde_json::to_string(&self.status).expect("a status serializes");
        if let Err(e) = crate::schema::write_atomically(p, &text) {
            tracing::debug!(path = %p.display(), %e, "run status not written");
        }
    }
}

impl Drop for StatusFile {
    fn drop(&mut self) {
        if let Some(p) = &self.path {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Whether `s` is a live run: its pid runs an orchestrator.
fn is_live(s: &RunStatus) -> bool {
    msgs::ipc::process_alive(s.pid) && msgs::ipc::exe_name(s.pid).is_some_and(|n| n == "orchestrator")
}

/// Every live run of this user, by name; stale status files are removed.
pub fn live_runs() -> Result<Vec<RunStatus>, msgs::ipc::IpcError> {
    let mut v = Vec::new();
    for p in msgs::ipc::status_paths()? {
        let Ok(text) = std::fs::read_to_string(&p) else { continue };
        match serde_json::from_str::<RunStatus>(&text) {
            Ok(s) if is_live(&s) => v.push(s),
            _ => {
                let _ = std::fs::remove_file(&p);
            }
        }
    }
    v.sort_by(|a, b| a.run.cmp(&b.run));
    Ok(v)
}

/// The `ps` table: one line a run.
pub fn table(runs: &[RunStatus]) -> String {
    let mut rows = vec![["NAME", "PID", "SCENARIO", "STEP", "STEPS/S", "TILES", "OUT"].map(String::from).to_vec()];
    for r in runs {
        rows.push(vec![
            r.run.clone(),
            r.pid.to_string(),
            format!("{} seed {}", r.scenario, r.seed),
            format!("{}/{}", r.step, r.steps),
            format!("{:.0}", r.steps_per_s),
            if r.hosts > 1 { format!("{} on {} hosts", r.tiles, r.hosts) } else { r.tiles.clone() },
            r.out.clone(),
        ]);
    }
    let widths: Vec<usize> = (0..7).map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
    let mut out = String::new();
    for r in &rows {
        let line: Vec<String> = r.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// Why a run could not be stopped.
#[derive(Debug, thiserror::Error)]
pub enum StopError {
    #[error("no live run named `{0}` (orchestrator ps lists the live runs)")]
    NoSuchRun(String),
    #[error("run `{run}`: signalling its orchestrator (pid {pid}): {source}")]
    Signal { run: String, pid: u32, source: std::io::Error },
    #[error("run `{run}`: its orchestrator (pid {pid}) still runs {waited:?} after SIGTERM")]
    StillRunning { run: String, pid: u32, waited: Duration },
    #[error(transparent)]
    Ipc(#[from] msgs::ipc::IpcError),
}

impl StopError {
    /// A name that is no live run is the user's input.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, StopError::NoSuchRun(_))
    }
}

/// Stop the live run `name` as Ctrl-C would (SIGTERM to its orchestrator, which ends the
/// run between two steps and its agents with it) and wait up to `wait` for it to be gone.
/// Returns its last status.
pub fn stop(name: &str, wait: Duration) -> Result<RunStatus, StopError> {
    let s = live_runs()?.into_iter().find(|s| s.run == name).ok_or_else(|| StopError::NoSuchRun(name.to_string()))?;
    msgs::ipc::terminate(s.pid).map_err(|e| StopError::Signal { run: s.run.clone(), pid: s.pid, source: e })?;
    let t = Instant::now();
    while is_live(&s) {
        if t.elapsed() > wait {
            return Err(StopError::StillRunning { run: s.run.clone(), pid: s.pid, waited: wait });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(run: &str, pid: u32) -> RunStatus {
        RunStatus {
            run: run.into(),
            pid,
            scenario: "paper-50".into(),
            seed: 1,
            out: "/tmp/x".into(),
            hosts: 1,
            tiles: "2x2".into(),
            step: 120,
            steps: 3000,
            steps_per_s: 812.4,
        }
    }

    #[test]
    fn the_pace_is_over_the_last_second_and_a_stall_lowers_it() {
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        let mut p = Pace::default();
        assert_eq!(p.at(at(0), 0), 0.0);
        // 100 steps every 100 ms: 1,000 steps/s
        for k in 1..=30u32 {
            let v = p.at(at(u64::from(k) * 100), k * 100);
            if k >= 10 {
                assert!((v - 1000.0).abs() < 1.0, "{k}: {v}");
            }
        }
        // stalled for 2 s, then 500 steps merged at once: about 500 over the last second
        // (not 500 steps in no time)
        assert!(p.at(at(5000), 3000) < 1.0);
        let v = p.at(at(5001), 3500);
        assert!(v > 100.0 && v < 600.0, "{v}");
    }

    #[test]
    fn the_table_lines_up_every_run() {
        let t = table(&[status("a", 10), status("longer-name", 12345)]);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 3, "{t}");
        assert!(lines[0].starts_with("NAME") && lines[0].contains("STEPS/S"), "{t}");
        let col = lines[0].find("PID").unwrap();
        assert_eq!(lines[1].find("10"), Some(col), "{t}");
        assert!(lines[2].contains("120/3000") && lines[2].contains("812") && lines[2].ends_with("/tmp/x"), "{t}");
    }

    #[test]
    fn a_stale_status_is_no_live_run_and_is_removed() {
        let name = format!("stale{}", std::process::id());
        let p = msgs::ipc::status_path(&name).unwrap();
        // this test process is alive but no orchestrator; pid 0 is no process at all
        for pid in [std::process::id(), 0] {
            std::fs::write(&p, serde_json::to_string(&status(&name, pid)).unwrap()).unwrap();
            assert!(!live_runs().unwrap().iter().any(|s| s.run == name));
            assert!(!p.exists(), "the stale status of pid {pid} stayed");
        }
        let e = stop(&name, Duration::from_secs(1)).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains(&name), "{e}");
    }
}
