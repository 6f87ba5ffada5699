//! `orchestrator bench`: the multi-process run against the in-process reference of the same
//! scenario. Each case runs in-process once and multi-process `runs` times (each run its own
//! iceoryx2 namespace); it prints the median and the spread of steps/s, wake-ups, messages,
//! context switches, memory and shared memory, the healed lost wake-ups, and whether every
//! multi-process folder is the in-process one (the equivalence rule). Figures, never
//! assertions: the exit status says only whether the folders were identical.

use crate::analysis::equal::differences;
use crate::runtime::config::{RawRunOptions, SchedArg};
use anyhow::{Context, Result};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One scenario, tiling and length.
#[derive(Debug, Clone)]
pub struct Case {
    pub scenario: String,
    pub tiles: String,
    pub steps: u32,
    pub seed: Option<u64>,
    /// Hosts the run spans (`--hosts`; 1: one host, no gateway).
    pub hosts: u16,
    /// The scheduling policy of the multi-process runs (`--sched`).
    pub sched: SchedArg,
}

/// The cases of the issue "Runs that never crawl", with their targets in steps/s.
pub fn suite() -> Vec<(Case, f64)> {
    let c = |s: &str, t: &str, n| Case { scenario: s.into(), tiles: t.into(), steps: n, seed: None, hosts: 1, sched: SchedArg::Batch };
    vec![(c("paper-100", "4x4", 2000), 1000.0), (c("paper-50", "2x2", 3000), 2500.0), (c("nav-100", "4x4", 500), 600.0)]
}

/// The scale case of the issue "Scale": swarm-200 on 2x2, 4x4 and 8x8 tiles; the target
/// (200 steps/s) is for 8x8.
pub fn scale() -> Vec<(Case, Option<f64>)> {
    let c = |t: &str| Case { scenario: "swarm-200".into(), tiles: t.into(), steps: 1000, seed: None, hosts: 1, sched: SchedArg::Batch };
    vec![(c("2x2"), None), (c("4x4"), None), (c("8x8"), Some(200.0))]
}

/// How the run grows with the tiling: one markdown row per case (medians over its runs).
pub fn growth(cases: &[Measured]) -> String {
    let mut s = String::from(
        "| tiles | processes | services | ports | shared memory | steps/s | place wake-ups per tile and step | context switches per step |\n|---|---|---|---|---|---|---|---|\n",
    );
    for m in cases {
        let col = |k: &str| median(m.multi.iter().map(|r| r["runtime"][k].as_f64().unwrap_or(f64::NAN)).collect());
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {:.0} | {:.1} MiB | {:.0} | {:.2} | {:.0} |",
            m.case.tiles,
            m.multi[0]["runtime"]["processes"],
            col("services"),
            col("ports"),
            col("shm_bytes") / 1048576.0,
            col("steps_per_s"),
            col("place_wakeups_per_step"),
            col("agent_context_switches_per_step"),
        );
    }
    s
}

/// What one case measured.
pub struct Measured {
    pub case: Case,
    pub inproc: Value,
    pub multi: Vec<Value>,
    /// Per multi-process run: the files that differ from the in-process folder.
    pub diffs: Vec<Vec<String>>,
    /// Per multi-process run, with a [`Ceiling`]: the ceiling's steps/s measured right after
    /// it (the pair shares its minute of the machine).
    pub ceilings: Vec<f64>,
    /// The same ceilings' CPU a step (microseconds, start-up left out; NaN if not printed).
    pub ceiling_cpu_us: Vec<f64>,
}

/// The wake-up ceiling with ports (`msgs/examples/wake_ceiling.rs`), run after every
/// multi-process run of a case with the case's tiles and UAVs, so that each run has its own
/// ceiling from the same minute: `run / ceiling` is the median of those pairs' ratios.
#[derive(Debug, Clone)]
pub struct Ceiling {
    /// The built `wake_ceiling` example.
    pub exe: PathBuf,
    /// Its steps (2,000 in `bench.sh --scale`).
    pub steps: u32,
}

impl Ceiling {
    /// One measurement of `tiles` with `uavs` UAVs: its steps/s and its CPU a step (us).
    fn measure(&self, tiles: &str, uavs: usize) -> Result<(f64, f64)> {
        let out = std::process::Command::new(&self.exe)
            .args([tiles, &uavs.to_string(), &self.steps.to_string(), "ports"])
            .stderr(std::process::Stdio::inherit())
            .output()
            .with_context(|| format!("starting the wake-up ceiling {}", self.exe.display()))?;
        let text = String::from_utf8_lossy(&out.stdout);
        anyhow::ensure!(out.status.success(), "the wake-up ceiling {} {tiles} ended with {}: {text}", self.exe.display(), out.status);
        let sps = parse_ceiling(&text).with_context(|| format!("no `steps/s` line in the output of {}: {text}", self.exe.display()))?;
        Ok((sps, parse_ceiling_cpu(&text).unwrap_or(f64::NAN)))
    }
}

/// The steps/s of a `wake_ceiling` report (its line `steps/s  N (...)`).
fn parse_ceiling(text: &str) -> Option<f64> {
    text.lines().find_map(|l| l.strip_prefix("steps/s")?.split_whitespace().next()?.parse().ok())
}

/// The CPU a step of a `wake_ceiling` report, in microseconds (its line `CPU per step  N us ...`).
fn parse_ceiling_cpu(text: &str) -> Option<f64> {
    text.lines().find_map(|l| l.strip_prefix("CPU per step")?.split_whitespace().next()?.parse().ok())
}

fn options(c: &Case, out: &Path, in_process: bool, run_name: Option<String>) -> Result<crate::RunOptions> {
    RawRunOptions {
        scenario: c.scenario.clone(),
        seed: c.seed,
        steps: Some(c.steps),
        out: Some(out.to_path_buf()),
        tiles: Some(c.tiles.clone()),
        in_process,
        force: true,
        lookahead: crate::runtime::config::DEFAULT_LOOKAHEAD,
        run_name,
        quiet: true,
        hosts: if in_process { 1 } else { c.hosts },
        sched: c.sched,
        ..Default::default()
    }
    .check()
    .map_err(|e| msgs::exit::BadInput::new(e).into())
}

/// Run one case: in-process once, then multi-process `runs` times, into `dir`; with a
/// `ceiling`, the ceiling after every multi-process run.
pub fn measure(c: &Case, runs: usize, dir: &Path, ceiling: Option<&Ceiling>) -> Result<Measured> {
    let ref_dir = dir.join("in-process");
    let inproc = crate::runtime::run::run_in_process(&options(c, &ref_dir, true, None)?).context("the in-process run")?;
    let inproc = serde_json::to_value(&inproc.summary)?;
    let (mut multi, mut diffs, mut ceilings, mut ceiling_cpu_us) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..runs {
        let out = dir.join(format!("multi-{i}"));
        let name = format!("bench{}_{}_{i}", std::process::id(), c.scenario.replace(|ch: char| !ch.is_ascii_alphanumeric(), ""));
        let opts = options(c, &out, false, Some(name))?;
        let s = crate::runtime::multi::run_multi_process(&opts)
            .with_context(|| format!("multi-process run {} of {} {}", i + 1, c.scenario, c.tiles))?;
        let s = serde_json::to_value(&s.summary)?;
        diffs.push(differences(&ref_dir, &out)?);
        multi.push(s);
        if let Some(ceiling) = ceiling {
            let (sps, cpu) = ceiling.measure(&c.tiles, opts.scenario.n_uavs())?;
            ceilings.push(sps);
            ceiling_cpu_us.push(cpu);
        }
    }
    Ok(Measured { case: c.clone(), inproc, multi, diffs, ceilings, ceiling_cpu_us })
}

/// One case under several scheduling policies, side by side: the in-process run once, then
/// `runs` rounds of one multi-process run per policy, the policies alternating within each
/// round, so that a machine that speeds up or slows down over the minutes weighs on every
/// policy alike. One [`Measured`] per policy, in the order given.
pub fn measure_policies(c: &Case, policies: &[SchedArg], runs: usize, dir: &Path) -> Result<Vec<Measured>> {
    let ref_dir = dir.join("in-process");
    let inproc = crate::runtime::run::run_in_process(&options(c, &ref_dir, true, None)?).context("the in-process run")?;
    let inproc = serde_json::to_value(&inproc.summary)?;
    let mut out: Vec<Measured> = policies
        .iter()
        .map(|&p| Measured {
            case: Case { sched: p, ..c.clone() },
            inproc: inproc.clone(),
            multi: Vec::new(),
            diffs: Vec::new(),
            ceilings: Vec::new(),
            ceiling_cpu_us: Vec::new(),
        })
        .collect();
    for i in 0..runs {
        for m in out.iter_mut() {
            let policy = crate::runtime::config::sched_name(m.case.sched);
            let run_dir = dir.join(format!("{policy}-{i}"));
            let name = format!("benchp{}_{policy}_{i}", std::process::id());
            let s = crate::runtime::multi::run_multi_process(&options(&m.case, &run_dir, false, Some(name))?)
                .with_context(|| format!("multi-process run {} of {} {} with --sched {policy}", i + 1, c.scenario, c.tiles))?;
            m.multi.push(serde_json::to_value(&s.summary)?);
            m.diffs.push(differences(&ref_dir, &run_dir)?);
            let _ = std::fs::remove_dir_all(&run_dir);
        }
    }
    Ok(out)
}

/// The policies of [`measure_policies`] side by side (medians, and each run's steps/s).
pub fn policies_table(ms: &[Measured]) -> String {
    let mut s = String::from(
        "| policy | steps/s (median) | each run | agent context switches per step | place wake-ups per tile and step | folders identical |\n|---|---|---|---|---|---|\n",
    );
    for m in ms {
        let col = |k: &str| m.multi.iter().map(|r| r["runtime"][k].as_f64().unwrap_or(f64::NAN)).collect::<Vec<f64>>();
        let each = col("steps_per_s").iter().map(|x| format!("{x:.0}")).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "| {} | {:.0} | {each} | {:.1} | {:.2} | {} of {} |",
            crate::runtime::config::sched_name(m.case.sched),
            median(col("steps_per_s")),
            median(col("agent_context_switches_per_step")),
            median(col("place_wakeups_per_step")),
            m.diffs.iter().filter(|d| d.is_empty()).count(),
            m.diffs.len()
        );
    }
    s
}

/// Each run's steps/s over the ceiling measured right after it, if the case has ceilings.
fn ratios(m: &Measured) -> Option<Vec<f64>> {
    (!m.ceilings.is_empty())
        .then(|| m.multi.iter().zip(&m.ceilings).map(|(r, c)| r["runtime"]["steps_per_s"].as_f64().unwrap_or(f64::NAN) / c).collect())
}

/// `run / ceiling` a tiling, from [`Ceiling`] pairs: medians, and the ratio of each pair.
pub fn ceiling_table(cases: &[Measured]) -> String {
    let mut s = String::from(
        "| tiles | run, steps/s | ceiling with ports, steps/s | run / ceiling (median of pairs) | each pair |\n|---|---|---|---|---|\n",
    );
    for m in cases {
        let Some(r) = ratios(m) else { continue };
        let run = median(m.multi.iter().map(|x| x["runtime"]["steps_per_s"].as_f64().unwrap_or(f64::NAN)).collect());
        let each = r.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", ");
        let _ = writeln!(s, "| {} | {run:.0} | {:.0} | {:.2} | {each} |", m.case.tiles, median(m.ceilings.clone()), median(r.clone()));
    }
    s
}

/// Where a step's CPU goes, a tiling (medians, ms a step, start-up left out): the run's by
/// kind of process; its ceiling's (the same processes, wake-ups and payloads, no model);
/// the model alone (the in-process run of the same tiling: one process, warm caches); and
/// what is left, the agents' own handling of what they send and receive.
pub fn cpu_table(cases: &[Measured]) -> String {
    let mut s = String::from(
        "| tiles | run: place agents + UAVs + orchestrator, ms a step | ceiling with ports | model alone (in-process) | left: the agents' own |\n|---|---|---|---|---|\n",
    );
    for m in cases.iter().filter(|m| !m.ceiling_cpu_us.is_empty()) {
        let [place, uav, orch] = cpu_per_step_us(m).map(|us| us / 1e3);
        let run = place + uav + orch;
        let ceiling = median(m.ceiling_cpu_us.clone()) / 1e3;
        let model = 1e3 / m.inproc["runtime"]["steps_per_s"].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "| {} | {place:.2} + {uav:.2} + {orch:.2} = {run:.2} | {ceiling:.2} | {model:.2} | {:.2} |",
            m.case.tiles,
            run - ceiling - model
        );
    }
    s
}

/// The median of the finite values (NaN: a figure a run did not have).
fn median(v: Vec<f64>) -> f64 {
    crate::stats::median(&v.into_iter().filter(|x| x.is_finite()).collect::<Vec<_>>()).unwrap_or(f64::NAN)
}

/// The table of one case.
pub fn render(m: &Measured, target: Option<f64>) -> String {
    let rt = |s: &Value, k: &str| s["runtime"][k].as_f64().unwrap_or(f64::NAN);
    let col = |k: &str| m.multi.iter().map(|s| rt(s, k)).collect::<Vec<f64>>();
    let sps = col("steps_per_s");
    let med = median(sps.clone());
    let ips = rt(&m.inproc, "steps_per_s");
    let spread = sps.iter().map(|x| format!("{x:.0}")).collect::<Vec<_>>().join(", ");
    let rss: Vec<f64> = m
        .multi
        .iter()
        .flat_map(|s| s["runtime"]["agents"].as_array().cloned().unwrap_or_default())
        .filter_map(|a| a["peak_rss_kib"].as_f64())
        .map(|k| k / 1024.0)
        .collect();
    let same = m.diffs.iter().filter(|d| d.is_empty()).count();
    let first = &m.multi[0];
    let mut rows: Vec<(String, String)> = vec![
        (
            "case".into(),
            format!("{} on {} tiles, {} steps, {} processes", m.case.scenario, m.case.tiles, m.case.steps, first["runtime"]["processes"]),
        ),
        ("steps/s multi-process".into(), format!("median {med:.0} of {} runs ({spread})", sps.len())),
        ("scheduling policy".into(), format!("{} (--sched)", first["runtime"]["sched"].as_str().unwrap_or("?"))),
        ("steps/s in-process".into(), format!("{ips:.0} (multi / in-process {:.3})", med / ips)),
        ("place wake-ups per tile and step".into(), format!("{:.2}", median(col("place_wakeups_per_step")))),
        ("orchestrator wake-ups per step".into(), format!("{:.2}", median(col("orchestrator_wakeups_per_step")))),
        ("messages per step".into(), format!("{:.1}", median(col("messages_per_step")))),
        ("agent context switches per step".into(), format!("{:.1}", median(col("agent_context_switches_per_step")))),
        ("CPU per step".into(), cpu_row(m)),
        (
            "host CPU stolen".into(),
            format!("{:.0} % of the machine's CPU time (median of the runs; the hypervisor's `steal`)", 100.0 * median(col("host_steal"))),
        ),
        ("healed lost wake-ups".into(), format!("{} (all runs)", col("healed_wakeups").iter().sum::<f64>())),
        ("start-up (hello to clock)".into(), format!("{:.2} s", median(col("setup_s")))),
        (
            "peak RSS per agent".into(),
            format!("max {:.1} MiB, median {:.1} MiB", rss.iter().cloned().fold(0.0, f64::max), median(rss.clone())),
        ),
        (
            "iceoryx2".into(),
            format!("{} services, {} ports, {} connections", median(col("services")), median(col("ports")), median(col("connections"))),
        ),
        ("shared memory".into(), format!("{:.1} MiB in {} files", median(col("shm_bytes")) / 1048576.0, median(col("shm_files")))),
        ("dropped messages".into(), format!("{}", col("dropped_messages").iter().sum::<f64>())),
        ("hosts".into(), hosts_row(m)),
        ("run folders identical".into(), format!("{same} of {} multi-process runs", m.diffs.len())),
    ];
    if let Some(r) = ratios(m) {
        let each = m.ceilings.iter().map(|x| format!("{x:.0}")).collect::<Vec<_>>().join(", ");
        let pairs = r.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", ");
        rows.insert(2, ("ceiling with ports".into(), format!("{each} steps/s, each right after its run")));
        rows.insert(3, ("run / ceiling".into(), format!("median {:.2} of {} pairs ({pairs})", median(r.clone()), r.len())));
    }
    if let Some(t) = target {
        rows.insert(2, ("target".into(), format!("{t:.0} steps/s: {}", if med >= t { "met" } else { "missed" })));
    }
    for d in m.diffs.iter().filter(|d| !d.is_empty()) {
        rows.push(("differing files".into(), d.join(", ")));
    }
    let w = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    let mut s = String::new();
    for (k, v) in rows {
        let _ = writeln!(s, "{k:<w$}  {v}");
    }
    s
}

/// The median over the runs of the CPU a step (us) of the place agents, the UAVs and the
/// orchestrator (`runtime.cpu_per_step_us`).
fn cpu_per_step_us(m: &Measured) -> [f64; 3] {
    ["place", "uav", "orchestrator"]
        .map(|k| median(m.multi.iter().map(|x| x["runtime"]["cpu_per_step_us"][k].as_f64().unwrap_or(f64::NAN)).collect()))
}

/// The CPU a step of the place agents, the UAVs and the orchestrator (medians over the runs).
fn cpu_row(m: &Measured) -> String {
    let [place, uav, orch] = cpu_per_step_us(m);
    format!("{:.0} us: place agents {place:.0}, UAVs {uav:.0}, orchestrator {orch:.0} (from the clock's start)", place + uav + orch)
}

/// What crossed hosts (medians over the runs), or "1" on one host.
fn hosts_row(m: &Measured) -> String {
    let h = |k: &str| median(m.multi.iter().map(|s| s["runtime"]["hosts"][k].as_f64().unwrap_or(f64::NAN)).collect());
    if m.case.hosts <= 1 {
        return "1 (no gateway)".into();
    }
    format!(
        "{}: per step {:.1} Zenoh messages, {:.1} frames, {:.1} KiB cross hosts; a hop (gateway to gateway, delivered) {:.0} us",
        m.case.hosts,
        h("batches_per_step"),
        h("frames_per_step"),
        h("bytes_per_step") / 1024.0,
        h("hop_latency_us")
    )
}

/// The same case on one host and on several, side by side (medians).
pub fn hosts_table(cases: &[Measured]) -> String {
    let mut s = String::from(
        "| hosts | processes | steps/s | Zenoh messages per step | frames per step | KiB per step | hop latency (us) |\n|---|---|---|---|---|---|---|\n",
    );
    for m in cases {
        let rt = |k: &str| median(m.multi.iter().map(|r| r["runtime"][k].as_f64().unwrap_or(f64::NAN)).collect());
        let h = |k: &str| median(m.multi.iter().map(|r| r["runtime"]["hosts"][k].as_f64().unwrap_or(0.0)).collect());
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {:.1} | {:.1} | {:.1} | {:.0} |",
            m.case.hosts,
            m.multi[0]["runtime"]["processes"],
            rt("steps_per_s"),
            h("batches_per_step"),
            h("frames_per_step"),
            h("bytes_per_step") / 1024.0,
            h("hop_latency_us"),
        );
    }
    s
}

/// Where the folders go: `keep`, or a fresh temporary folder removed afterwards.
pub fn work_dir(keep: Option<&Path>) -> Result<(PathBuf, bool)> {
    match keep {
        Some(d) => Ok((d.to_path_buf(), false)),
        None => {
            let d = std::env::temp_dir().join(format!("swarm-bench-{}", std::process::id()));
            std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
            Ok((d, true))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(vec![]).is_nan());
    }

    #[test]
    fn a_ceiling_report_gives_its_steps_per_second() {
        let text = "processes                  164 (64 tiles, 100 UAVs)\nsteps/s                    218 (2000 steps in 9.19 s)\nCPU per step               9430 us\n";
        assert_eq!(parse_ceiling(text), Some(218.0));
        assert_eq!(parse_ceiling("processes 5\n"), None);
        assert_eq!(parse_ceiling("steps/s  many\n"), None);
        assert_eq!(parse_ceiling_cpu(text), Some(9430.0));
        assert_eq!(parse_ceiling_cpu("steps/s 5\n"), None);
    }

    #[test]
    fn run_over_ceiling_pairs_each_run_with_its_own_ceiling() {
        let run = |sps: f64| serde_json::json!({ "runtime": { "steps_per_s": sps } });
        let c = scale().remove(0).0;
        let m = Measured {
            case: c,
            inproc: run(1.0),
            multi: vec![run(100.0), run(50.0), run(90.0)],
            diffs: vec![],
            ceilings: vec![200.0, 200.0, 100.0],
            ceiling_cpu_us: vec![3000.0, 2000.0, 2500.0],
        };
        assert_eq!(ratios(&m), Some(vec![0.5, 0.25, 0.9]));
        assert!(ceiling_table(&[m]).contains("| 2x2 | 90 | 200 | 0.50 | 0.50, 0.25, 0.90 |"));
    }

    #[test]
    fn the_cpu_table_splits_a_step_into_the_ceiling_the_model_and_the_rest() {
        let run = |place: f64, uav: f64| serde_json::json!({ "runtime": { "steps_per_s": 100.0, "cpu_per_step_us": { "place": place, "uav": uav, "orchestrator": 500.0 } } });
        let m = Measured {
            case: scale().remove(0).0,
            // the model alone: 1,000 steps/s in one process, 1 ms a step
            inproc: serde_json::json!({ "runtime": { "steps_per_s": 1000.0 } }),
            multi: vec![run(4000.0, 2000.0), run(5000.0, 3000.0), run(6000.0, 1000.0)],
            diffs: vec![],
            ceilings: vec![200.0, 200.0, 200.0],
            ceiling_cpu_us: vec![3000.0, 2000.0, 2500.0],
        };
        // medians: place 5 ms, UAVs 2 ms, orchestrator 0.5 ms; ceiling 2.5 ms; model 1 ms
        let t = cpu_table(&[m]);
        assert!(t.contains("| 2x2 | 5.00 + 2.00 + 0.50 = 7.50 | 2.50 | 1.00 | 4.00 |"), "{t}");
    }

    #[test]
    fn the_suite_holds_the_three_targets() {
        let s = suite();
        assert_eq!(s.len(), 3);
        assert!(s.iter().all(|(c, t)| *t > 0.0 && c.steps > 0));
    }
}
