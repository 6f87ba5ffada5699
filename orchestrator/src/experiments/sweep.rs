//! `orchestrator sweep`: a grid of in-process runs over scenario parameters and seeds, in
//! the manner of NetLogo's BehaviorSpace.
//!
//! `--param key=v1,v2,...` (repeatable; at most two keys with more than one value, the others
//! are fixed settings) times `--seeds N` (seeds 1..=N) gives one run per combination, each in
//! its own folder `OUT/<key>=<value>[/<key2>=<value2>]/seed-<s>/`, exactly the folder
//! `orchestrator run --in-process --param key=value ... --seed s` writes. Runs go in
//! parallel on up to `--jobs` threads. `OUT/sweep.csv` gets one row per run in grid order
//! (first key outermost, seeds innermost) whatever order they finish in, with the figures
//! read back from each run's `summary.json`; `OUT/sweep.png` and `OUT/sweep.svg` plot them.
//!
//! Every combination is checked ([`plan`]) before anything is written.

use crate::analysis::folder::{self, Summary};
use crate::analysis::plot::{colour, size, Align, Axis, Canvas, Chart, Legend, Rect, Series};
use crate::runtime::config::{RawRunOptions, RunOptions, StrategyArg};
use crate::UsageError;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Bad sweep input: exit code 2, nothing written.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("--param `{0}`: expected key=value[,value...], e.g. p_random=0,0.1,0.2")]
    Syntax(String),
    #[error("--param {key}: value `{value}` is listed twice")]
    DuplicateValue { key: String, value: String },
    #[error("--param {0} is given twice")]
    DuplicateKey(String),
    #[error("--param: at most two parameters may take more than one value; {0} do")]
    TooManyVarying(usize),
    #[error("--param seed: a sweep sets the seeds with --seeds N")]
    Seed,
    #[error("--param {key}={value}: the value makes a folder name that another value makes too")]
    FolderClash { key: String, value: String },
    #[error("a sweep needs at least one --param key=v1,v2,...")]
    NoParam,
    #[error("--seeds {0}: must be at least 1")]
    Seeds(u32),
    #[error("--jobs {0}: must be at least 1")]
    Jobs(usize),
    /// A value the scenario refuses (names the key and the value).
    #[error("{point}: {source}")]
    Run { point: String, source: UsageError },
}

/// One swept parameter and its values, as typed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Param {
    pub key: String,
    pub values: Vec<String>,
}

/// Parse `key=v1,v2,...`.
pub fn parse_param(spec: &str) -> Result<Param, SweepError> {
    let (key, vals) = spec.split_once('=').ok_or_else(|| SweepError::Syntax(spec.to_string()))?;
    let key = key.trim();
    let values: Vec<String> = vals.split(',').map(|v| v.trim().to_string()).collect();
    if key.is_empty() || values.iter().any(String::is_empty) {
        return Err(SweepError::Syntax(spec.to_string()));
    }
    if key == "seed" {
        return Err(SweepError::Seed);
    }
    for (i, v) in values.iter().enumerate() {
        if values[..i].contains(v) {
            return Err(SweepError::DuplicateValue { key: key.to_string(), value: v.clone() });
        }
    }
    Ok(Param { key: key.to_string(), values })
}

/// What `orchestrator sweep` was asked.
#[derive(Debug, Clone)]
pub struct SweepRequest {
    pub scenario: String,
    pub params: Vec<String>,
    pub seeds: u32,
    pub out: PathBuf,
    pub jobs: usize,
    pub steps: Option<u32>,
    pub strategy: Option<String>,
    pub force: bool,
}

/// One run of the grid.
#[derive(Debug, Clone)]
pub struct Point {
    /// One value per parameter, in parameter order.
    pub values: Vec<String>,
    pub seed: u64,
    /// The run folder, relative to the sweep folder.
    pub folder: PathBuf,
    pub options: RunOptions,
}

/// A checked sweep: every run's options are valid.
#[derive(Debug, Clone)]
pub struct Plan {
    pub params: Vec<Param>,
    pub points: Vec<Point>,
    pub out: PathBuf,
    pub jobs: usize,
}

impl Plan {
    /// The parameters with more than one value (the plot's x axis and series), by index.
    pub fn varying(&self) -> Vec<usize> {
        (0..self.params.len()).filter(|&i| self.params[i].values.len() > 1).collect()
    }
}

/// A value as a piece of a folder name: letters, digits and `.+-_` stay, the rest become `_`.
fn path_safe(v: &str) -> String {
    v.chars().map(|c| if c.is_ascii_alphanumeric() || ".+-_".contains(c) { c } else { '_' }).collect()
}

/// Check the request and build every run's options. Nothing is written.
pub fn plan(req: &SweepRequest) -> Result<Plan, SweepError> {
    if req.params.is_empty() {
        return Err(SweepError::NoParam);
    }
    if req.seeds < 1 {
        return Err(SweepError::Seeds(req.seeds));
    }
    if req.jobs < 1 {
        return Err(SweepError::Jobs(req.jobs));
    }
    let params = req.params.iter().map(|p| parse_param(p)).collect::<Result<Vec<_>, _>>()?;
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.key == p.key) {
            return Err(SweepError::DuplicateKey(p.key.clone()));
        }
        let mut names: Vec<String> = Vec::new();
        for v in &p.values {
            let n = path_safe(v);
            if names.contains(&n) {
                return Err(SweepError::FolderClash { key: p.key.clone(), value: v.clone() });
            }
            names.push(n);
        }
    }
    let varying = params.iter().filter(|p| p.values.len() > 1).count();
    if varying > 2 {
        return Err(SweepError::TooManyVarying(varying));
    }
    // the grid: first parameter outermost, seeds innermost
    let mut combos: Vec<Vec<String>> = vec![Vec::new()];
    for p in &params {
        combos = combos.into_iter().flat_map(|c| p.values.iter().map(move |v| [c.clone(), vec![v.clone()]].concat())).collect();
    }
    let strategy = req
        .strategy
        .as_deref()
        .map(StrategyArg::parse)
        .transpose()
        .map_err(|e| SweepError::Run { point: "--strategy".into(), source: e })?;
    let mut points = Vec::new();
    for values in combos {
        let name: Vec<String> = params.iter().zip(&values).map(|(p, v)| format!("{}={}", p.key, path_safe(v))).collect();
        for seed in 1..=req.seeds as u64 {
            let folder = name.iter().collect::<PathBuf>().join(format!("seed-{seed}"));
            let raw = RawRunOptions {
                scenario: req.scenario.clone(),
                seed: Some(seed),
                steps: req.steps,
                out: Some(req.out.join(&folder)),
                strategy,
                params: params.iter().zip(&values).map(|(p, v)| format!("{}={v}", p.key)).collect(),
                in_process: true,
                force: req.force,
                lookahead: crate::runtime::config::DEFAULT_LOOKAHEAD,
                stall_timeout_s: 30,
                quiet: true,
                ..Default::default()
            };
            let point = format!("{} seed {seed}", name.join(" "));
            let options = raw.check().map_err(|e| SweepError::Run { point, source: e })?;
            points.push(Point { values: values.clone(), seed, folder, options });
        }
    }
    Ok(Plan { params, points, out: req.out.clone(), jobs: req.jobs })
}

/// One row of `sweep.csv`: the run's parameter values and seed, and its figures from
/// `summary.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub values: Vec<String>,
    pub seed: u64,
    pub first_all_found_step: Option<u32>,
    pub final_coverage: f64,
    pub mean_revisit_response: Option<f64>,
    pub targets_found: u32,
    pub targets: u32,
    pub revisits: u32,
    pub folder: String,
}

impl Row {
    pub fn from_summary(p: &Point, s: &Summary) -> Row {
        Row {
            values: p.values.clone(),
            seed: p.seed,
            first_all_found_step: s.first_all_found_step,
            final_coverage: s.coverage,
            mean_revisit_response: s.revisit_response.mean,
            targets_found: s.targets_found,
            targets: s.targets,
            revisits: s.revisits,
            folder: p.folder.to_string_lossy().into_owned(),
        }
    }
}

/// `sweep.csv` columns after the parameters.
pub const FIGURE_COLUMNS: [&str; 8] =
    ["seed", "first_all_found_step", "final_coverage", "mean_revisit_response", "targets_found", "targets", "revisits", "run"];

/// A CSV field: quoted if it holds a comma or a quote.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The whole `sweep.csv`: header, then one row per run. Missing figures (never all found,
/// no revisit) are empty fields; floats print as Rust's `{}`, which reads back exactly.
pub fn csv(params: &[Param], rows: &[Row]) -> String {
    let mut s: String =
        params.iter().map(|p| csv_field(&p.key)).chain(FIGURE_COLUMNS.iter().map(|c| c.to_string())).collect::<Vec<_>>().join(",");
    s.push('\n');
    let opt = |v: Option<String>| v.unwrap_or_default();
    for r in rows {
        let mut f: Vec<String> = r.values.iter().map(|v| csv_field(v)).collect();
        f.extend([
            r.seed.to_string(),
            opt(r.first_all_found_step.map(|v| v.to_string())),
            r.final_coverage.to_string(),
            opt(r.mean_revisit_response.map(|v| v.to_string())),
            r.targets_found.to_string(),
            r.targets.to_string(),
            r.revisits.to_string(),
            csv_field(&r.folder),
        ]);
        s.push_str(&f.join(","));
        s.push('\n');
    }
    s
}

/// Prepare the sweep folder: create it; refuse a non-empty one unless `force`.
pub fn prepare_out(out: &Path, force: bool) -> Result<()> {
    if out.exists() {
        if !out.is_dir() {
            bail!("output {} exists and is not a folder", out.display());
        }
        let non_empty = std::fs::read_dir(out).with_context(|| format!("reading {}", out.display()))?.next().is_some();
        if non_empty && !force {
            bail!("output folder {} is not empty; pass --force to overwrite it", out.display());
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))
}

/// Run one point and read its row back from the folder it wrote.
pub fn run_point(p: &Point) -> Result<Row> {
    crate::run(&p.options).with_context(|| format!("run {}", p.folder.display()))?;
    let s = folder::read_summary(&p.options.out)?;
    Ok(Row::from_summary(p, &s))
}

/// Run every point on up to `plan.jobs` threads; rows come back in grid order. After a
/// failure no new run starts, and the first failure (in grid order) is returned.
/// `done(i, row)` is called as each run finishes (from the worker thread).
pub fn run_all(plan: &Plan, done: &(dyn Fn(usize, &Row) + Sync)) -> Result<Vec<Row>> {
    let n = plan.points.len();
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Mutex<Vec<Option<Result<Row>>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..plan.jobs.min(n) {
            s.spawn(|| loop {
                if failed.load(Ordering::SeqCst) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= n {
                    break;
                }
                let r = run_point(&plan.points[i]);
                match &r {
                    Ok(row) => done(i, row),
                    Err(_) => failed.store(true, Ordering::SeqCst),
                }
                results.lock().expect("no worker panics while holding the lock")[i] = Some(r);
            });
        }
    });
    let mut rows = Vec::with_capacity(n);
    for (i, r) in results.into_inner().expect("the workers are done").into_iter().enumerate() {
        match r {
            Some(Ok(row)) => rows.push(row),
            Some(Err(e)) => return Err(e),
            None => bail!("run {} did not start because an earlier run failed", plan.points[i].folder.display()),
        }
    }
    Ok(rows)
}

/// Write `sweep.csv`, `sweep.png` and `sweep.svg` into the sweep folder; returns the CSV's
/// and the PNG's paths.
pub fn write_outputs(plan: &Plan, rows: &[Row], title: &str) -> Result<(PathBuf, PathBuf)> {
    let c = plan.out.join("sweep.csv");
    std::fs::write(&c, csv(&plan.params, rows)).with_context(|| format!("writing {}", c.display()))?;
    let [p, _svg] = plot(plan, rows, title).save(&plan.out, "sweep")?;
    Ok((c, p))
}

/// The x positions of the values of parameter `i`: the numbers themselves if every value is
/// one, else 0, 1, 2 ... in the order given; with tick labels as typed.
fn x_positions(p: &Param) -> (Vec<f64>, Vec<(f64, String)>) {
    let nums: Option<Vec<f64>> = p.values.iter().map(|v| v.parse::<f64>().ok().filter(|x| x.is_finite())).collect();
    let xs = nums.unwrap_or_else(|| (0..p.values.len()).map(|i| i as f64).collect());
    let ticks = xs.iter().zip(&p.values).map(|(&x, v)| (x, v.clone())).collect();
    (xs, ticks)
}

/// Three panels against the first varying parameter (first-all-found step, final coverage,
/// mean revisit response); one colour per value of the second; a dot per run, a line through
/// the means.
pub fn plot(plan: &Plan, rows: &[Row], title: &str) -> Canvas {
    let varying = plan.varying();
    let xi = varying.first().copied().unwrap_or(0);
    let si = varying.get(1).copied();
    let (xs, ticks) = x_positions(&plan.params[xi]);
    let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let pad = if hi > lo { (hi - lo) * 0.06 } else { 0.5 };
    let groups: Vec<Option<String>> = match si {
        Some(s) => plan.params[s].values.iter().cloned().map(Some).collect(),
        None => vec![None],
    };
    type Metric = fn(&Row) -> Option<f64>;
    let metrics: [(&str, &str, Metric); 3] = [
        ("all targets first found", "step", |r| r.first_all_found_step.map(f64::from)),
        ("final coverage", "coverage", |r| Some(r.final_coverage)),
        ("mean revisit response", "steps", |r| r.mean_revisit_response),
    ];
    let mut c = Canvas::new(1320, 30 + 400);
    c.text(660.0, 8.0, title, size::TITLE, colour::TEXT, Align::Centre);
    for (m, (name, unit, get)) in metrics.iter().enumerate() {
        let mut ch = Chart::new(*name, Axis::new(plan.params[xi].key.clone()), Axis::new(*unit));
        ch.x.range = Some((lo - pad, hi + pad));
        ch.x.ticks = Some(ticks.clone());
        ch.legend = if si.is_some() { Legend::TopRight } else { Legend::Hidden };
        let mut empty = true;
        for (g, gv) in groups.iter().enumerate() {
            let col = colour::series(g);
            let mut dots = Vec::new();
            let mut means = Vec::new();
            for (vi, v) in plan.params[xi].values.iter().enumerate() {
                let ys: Vec<f64> = rows
                    .iter()
                    .filter(|r| &r.values[xi] == v && gv.as_ref().is_none_or(|gv| si.is_some_and(|s| &r.values[s] == gv)))
                    .filter_map(get)
                    .collect();
                dots.extend(ys.iter().map(|&y| (xs[vi], y)));
                if !ys.is_empty() {
                    means.push((xs[vi], ys.iter().sum::<f64>() / ys.len() as f64));
                }
            }
            empty &= dots.is_empty();
            let label = gv.as_ref().map(|v| format!("{}={v}", plan.params[si.expect("grouped")].key)).unwrap_or_default();
            ch.add(Series::line(label, col, means).with_width(2.0));
            ch.add(Series::points("", col, dots, 3.0).with_alpha(0.55));
        }
        if empty {
            ch.note = Some("no run has this figure".into());
            ch.y.range = Some((0.0, 1.0));
        }
        if m == 1 && !empty {
            ch.y.range = Some((0.0, 1.0));
        }
        c.chart(Rect::new(m as i32 * 440, 30, 440, 400), &ch);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(params: &[&str]) -> SweepRequest {
        SweepRequest {
            scenario: "paper-50".into(),
            params: params.iter().map(|s| s.to_string()).collect(),
            seeds: 2,
            out: PathBuf::from("/tmp/never-written"),
            jobs: 2,
            steps: Some(10),
            strategy: None,
            force: false,
        }
    }

    #[test]
    fn params_parse_and_refuse_nonsense() {
        assert_eq!(
            parse_param("p_random=0, 0.1,0.4").unwrap(),
            Param { key: "p_random".into(), values: vec!["0".into(), "0.1".into(), "0.4".into()] }
        );
        assert!(matches!(parse_param("p_random"), Err(SweepError::Syntax(_))));
        assert!(matches!(parse_param("p_random=0,,1"), Err(SweepError::Syntax(_))));
        assert!(matches!(parse_param("=1"), Err(SweepError::Syntax(_))));
        assert!(matches!(parse_param("seed=1,2"), Err(SweepError::Seed)));
        let e = parse_param("sd=3,4,3").unwrap_err().to_string();
        assert!(e.contains("sd") && e.contains('3') && e.contains("twice"), "{e}");
    }

    #[test]
    fn the_grid_is_in_order_and_every_run_is_checked() {
        let p = plan(&req(&["p_random=0,0.4", "sd=3,4,5"])).unwrap();
        assert_eq!(p.points.len(), 2 * 3 * 2);
        let order: Vec<(String, String, u64)> = p.points.iter().map(|x| (x.values[0].clone(), x.values[1].clone(), x.seed)).collect();
        assert_eq!(order[0], ("0".into(), "3".into(), 1));
        assert_eq!(order[1], ("0".into(), "3".into(), 2));
        assert_eq!(order[2], ("0".into(), "4".into(), 1));
        assert_eq!(order[11], ("0.4".into(), "5".into(), 2));
        let last = &p.points[11];
        assert_eq!(last.folder, PathBuf::from("p_random=0.4/sd=5/seed-2"));
        assert_eq!((last.options.scenario.p_random, last.options.scenario.sd, last.options.scenario.seed), (0.4, 5, 2));
        assert_eq!(last.options.steps, 10);
        assert!(last.options.in_process && !last.options.progress);
        assert_eq!(last.options.out, PathBuf::from("/tmp/never-written/p_random=0.4/sd=5/seed-2"));
        assert_eq!(p.varying(), vec![0, 1]);
    }

    #[test]
    fn bad_values_are_refused_before_anything_runs() {
        let e = plan(&req(&["p_random=0,1.5"])).unwrap_err().to_string();
        assert!(e.contains("p_random") && e.contains("1.5"), "{e}");
        let e = plan(&req(&["bogus=1,2"])).unwrap_err().to_string();
        assert!(e.contains("bogus"), "{e}");
        assert!(matches!(plan(&req(&["sd=3,4", "q=1,2", "d0=3,4"])), Err(SweepError::TooManyVarying(3))));
        // fixed settings do not count toward the two
        assert_eq!(plan(&req(&["sd=3,4", "q=1,2", "d0=3"])).unwrap().varying(), vec![0, 1]);
        assert!(matches!(plan(&req(&["sd=3", "sd=4"])), Err(SweepError::DuplicateKey(_))));
        assert!(matches!(plan(&req(&[])), Err(SweepError::NoParam)));
        assert!(matches!(plan(&SweepRequest { seeds: 0, ..req(&["sd=3"]) }), Err(SweepError::Seeds(0))));
        assert!(matches!(plan(&SweepRequest { jobs: 0, ..req(&["sd=3"]) }), Err(SweepError::Jobs(0))));
        assert!(matches!(plan(&req(&["name=a/b,a_b"])), Err(SweepError::FolderClash { .. })));
        let e = plan(&SweepRequest { strategy: Some("greedy".into()), ..req(&["sd=3"]) }).unwrap_err().to_string();
        assert!(e.contains("greedy"), "{e}");
    }

    #[test]
    fn csv_rows_print_exact_figures_and_leave_missing_ones_empty() {
        let params = vec![Param { key: "p_random".into(), values: vec!["0.1".into()] }];
        let rows = vec![
            Row {
                values: vec!["0.1".into()],
                seed: 1,
                first_all_found_step: Some(105),
                final_coverage: 0.1 + 0.2,
                mean_revisit_response: None,
                targets_found: 5,
                targets: 5,
                revisits: 0,
                folder: "p_random=0.1/seed-1".into(),
            },
            Row {
                values: vec!["0.1".into()],
                seed: 2,
                first_all_found_step: None,
                final_coverage: 1.0,
                mean_revisit_response: Some(12.5),
                targets_found: 4,
                targets: 5,
                revisits: 2,
                folder: "a,b".into(),
            },
        ];
        let s = csv(&params, &rows);
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines[0], "p_random,seed,first_all_found_step,final_coverage,mean_revisit_response,targets_found,targets,revisits,run");
        assert_eq!(lines[1], "0.1,1,105,0.30000000000000004,,5,5,0,p_random=0.1/seed-1");
        assert_eq!(lines[2], "0.1,2,,1,12.5,4,5,2,\"a,b\"");
        assert_eq!(lines[1].split(',').nth(3).unwrap().parse::<f64>().unwrap(), 0.1 + 0.2);
    }

    #[test]
    fn categorical_values_sit_at_their_index() {
        let (xs, ticks) = x_positions(&Param { key: "strategy".into(), values: vec!["pheromone".into(), "exhaustive".into()] });
        assert_eq!(xs, vec![0.0, 1.0]);
        assert_eq!(ticks[1], (1.0, "exhaustive".to_string()));
        let (xs, _) = x_positions(&Param { key: "p".into(), values: vec!["0".into(), "0.4".into()] });
        assert_eq!(xs, vec![0.0, 0.4]);
    }
}
