//! `orchestrator report DIR`: the paper's experiments, read back from the run folders
//! `launch-scripts/reproduce-paper.sh` writes under `DIR`, into `DIR/REPORT.md` and the
//! figures `DIR/figures/*.png` and `*.svg`.
//!
//! Layout (every run folder `seed-<N>/` is an ordinary run folder):
//!
//! | folder | runs | figures |
//! |---|---|---|
//! | `paper-50/pheromone/`, `paper-100/pheromone/` | the swarm, one per seed | 4, 5, 6 |
//! | `paper-50/exhaustive/`, `paper-100/exhaustive/` | the boustrophedon baseline | 6 |
//! | `fig7/` | one paper-50 run with fields dumped at the steps `fig7-steps` picks | 7 |
//! | `robustness/<strategy>-lose-<K>/` | paper-50 with the last K UAVs lost at a fixed step | Section 4.3.3 |
//! | `nav-100/vector/`, `nav-100/scalar/` | navigation with either leader | 9, 10 |
//!
//! Every number in the report is computed here from the runs' `summary.json` (and
//! `metrics.csv` for curves, `events.jsonl` and `fields/` for Fig. 7); the paper's numbers
//! are the constants below. An experiment whose folder is absent is reported as not run.

mod sections;
pub mod stats;

use crate::analysis::folder::{self, FolderError, MetricRow, Summary};
use crate::analysis::run_plots::PlotError;
use std::path::{Path, PathBuf};

/// All five targets of the 50x50 map first found at this step (one run, Fig. 7a).
pub const PAPER_ALL_FOUND_50: u32 = 185;
/// 50x50 revisit responses "basically controlled within 20 to 80" steps (Fig. 5a).
pub const PAPER_REVISIT_50: (u32, u32) = (20, 80);
/// Fig. 7c: the target pheromone at step 670, when three targets signal.
pub const PAPER_FIG7C: (u32, u32) = (670, 3);
/// The paper's leader arrival steps (Fig. 10): vector, scalar.
pub const PAPER_ARRIVAL: (u32, u32) = (67, 102);

use crate::paper::{map_folder, nav_folder};
/// The folders of the experiments: the plan `reproduce-paper.sh` runs (`orchestrator paper-plan`).
pub use crate::paper::{FIG7, LEADERS, MAPS, NAV, NAV_STUDY, ROBUSTNESS, STRATEGIES};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{}: not a folder", .0.display())]
    NotADir(PathBuf),
    #[error("{}: no experiment folders in it (expected paper-50/pheromone/seed-1/ ..., see `orchestrator report --help`)", .0.display())]
    Empty(PathBuf),
    #[error(transparent)]
    Folder(#[from] FolderError),
    #[error("{}: {reason}", folder.display())]
    Inconsistent { folder: PathBuf, reason: String },
    #[error("writing {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Plot(#[from] PlotError),
}

impl ReportError {
    /// Bad input (a missing, malformed or mixed-up run folder) rather than a failure to write.
    pub fn is_input(&self) -> bool {
        !matches!(self, ReportError::Write { .. } | ReportError::Plot(PlotError::Write { .. } | PlotError::Save(_)))
    }
}

/// One finished run.
#[derive(Debug, Clone)]
pub struct Run {
    pub dir: PathBuf,
    pub summary: Summary,
    pub metrics: Vec<MetricRow>,
    /// How it ran, from `summary.json`'s `"runtime"`: e.g. `multi-process 2x2`.
    pub how: String,
    /// `scenario.toml`.
    pub scenario: toml::Table,
}

impl Run {
    pub fn coverage(&self) -> Vec<f64> {
        self.metrics.iter().map(|m| m.coverage).collect()
    }
    pub fn found(&self) -> Vec<f64> {
        self.metrics.iter().map(|m| m.targets_found as f64).collect()
    }
}

pub fn load_run(dir: &Path) -> Result<Run, ReportError> {
    folder::check_complete(dir)?;
    let summary = folder::read_summary(dir)?;
    let metrics = folder::read_metrics(dir)?;
    if metrics.len() != summary.steps as usize || metrics.iter().enumerate().any(|(i, m)| m.step != i as u32 + 1) {
        return Err(ReportError::Inconsistent {
            folder: dir.to_path_buf(),
            reason: format!("metrics.csv has {} rows, not one for each of the {} steps of summary.json", metrics.len(), summary.steps),
        });
    }
    let how = summary.runtime.as_ref().map_or("? ?".to_string(), |rt| format!("{} {}", rt.mode(), rt.tiles()));
    let scenario = folder::read_scenario_table(dir)?;
    Ok(Run { dir: dir.to_path_buf(), summary, metrics, how, scenario })
}

/// The runs of one experiment folder, by seed.
#[derive(Debug, Clone)]
pub struct Group {
    /// The folder, relative to the report's folder (e.g. `paper-50/pheromone`).
    pub rel: String,
    pub runs: Vec<Run>,
    /// Sub-folders without a `complete.json` (runs that did not finish).
    pub unfinished: Vec<String>,
}

impl Group {
    pub fn steps(&self) -> u32 {
        self.runs[0].summary.steps
    }
    pub fn scenario(&self) -> &str {
        &self.runs[0].summary.scenario
    }
    pub fn seeds(&self) -> Vec<u64> {
        self.runs.iter().map(|r| r.summary.seed).collect()
    }
    /// `1-10` for consecutive seeds, else the list.
    pub fn seed_text(&self) -> String {
        let s = self.seeds();
        let consecutive = s.windows(2).all(|w| w[1] == w[0] + 1);
        if s.len() > 2 && consecutive {
            format!("{}-{}", s[0], s[s.len() - 1])
        } else {
            s.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ")
        }
    }
    /// The distinct ways the runs ran.
    pub fn how(&self) -> String {
        let mut v: Vec<&str> = self.runs.iter().map(|r| r.how.as_str()).collect();
        v.sort_unstable();
        v.dedup();
        v.join(", ")
    }
    /// Values of one figure over the runs.
    pub fn values(&self, f: impl Fn(&Summary) -> Option<f64>) -> Vec<f64> {
        self.runs.iter().filter_map(|r| f(&r.summary)).collect()
    }
}

/// What each run of a group must be.
#[derive(Debug, Clone, Copy)]
enum Expect<'a> {
    Strategy(&'a str),
    Leader(&'a str),
    Lost(&'a str, u32),
}

/// Load `root/rel/*/` if the folder exists; check that every run is what the folder says
/// and that the runs differ in their seed only.
fn load_group(root: &Path, rel: &str, expect: Expect) -> Result<Option<Group>, ReportError> {
    let dir = root.join(rel);
    if !dir.is_dir() {
        return Ok(None);
    }
    let mut subs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| FolderError::Io { path: dir.clone(), source: e })?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    subs.sort();
    let mut runs = Vec::new();
    let mut unfinished = Vec::new();
    for s in subs {
        if !folder::is_complete(&s) {
            unfinished.push(s.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
            continue;
        }
        let run = load_run(&s)?;
        let bad = |reason: String| ReportError::Inconsistent { folder: s.clone(), reason };
        let sm = &run.summary;
        match expect {
            Expect::Strategy(st) if sm.strategy != st => return Err(bad(format!("strategy {}, but {rel} holds {st} runs", sm.strategy))),
            Expect::Leader(l) if sm.leader.as_deref() != Some(l) => {
                return Err(bad(format!(
                    "leader {}, but {rel} holds {l}-leader runs",
                    sm.leader.as_deref().unwrap_or("none (not a navigation run)")
                )))
            }
            Expect::Lost(st, k) => {
                if sm.strategy != st {
                    return Err(bad(format!("strategy {}, but {rel} holds {st} runs", sm.strategy)));
                }
                let lost = sm.lost.as_ref().map_or(0, |l| l.uavs.len() as u32);
                if lost != k {
                    return Err(bad(format!("{lost} UAVs lost, but {rel} holds runs that lose {k}")));
                }
            }
            _ => {}
        }
        if let Some(first) = runs.first() {
            let f: &Run = first;
            let (a, b) = (&f.summary, sm);
            if (a.scenario.as_str(), a.steps, a.uavs, a.targets) != (b.scenario.as_str(), b.steps, b.uavs, b.targets) {
                return Err(bad(format!(
                    "{} with {} steps, {} UAVs and {} targets, unlike {} ({} with {} steps, {} UAVs, {} targets): a folder holds one experiment",
                    b.scenario,
                    b.steps,
                    b.uavs,
                    b.targets,
                    f.dir.display(),
                    a.scenario,
                    a.steps,
                    a.uavs,
                    a.targets
                )));
            }
            if runs.iter().any(|r: &Run| r.summary.seed == b.seed) {
                return Err(bad(format!("seed {} appears twice in {rel}", b.seed)));
            }
        }
        runs.push(run);
    }
    if runs.is_empty() && unfinished.is_empty() {
        return Ok(None);
    }
    runs.sort_by_key(|r| r.summary.seed);
    Ok(Some(Group { rel: rel.to_string(), runs, unfinished }))
}

/// The paper-50 run of Fig. 7, with its fields at the two dumped steps.
#[derive(Debug, Clone)]
pub struct Fig7 {
    pub run: Run,
    pub world: folder::World,
    pub traj: folder::Trajectories,
    pub events: folder::Events,
    pub lambdas: folder::Lambdas,
    /// Fields at the all-found step (7a, 7b) and at the revisit step (7c, 7d), if dumped.
    pub found: Option<folder::Fields>,
    pub revisit: Option<folder::Fields>,
}

/// The robustness runs of one strategy and number of lost UAVs.
#[derive(Debug, Clone)]
pub struct Loss {
    pub strategy: String,
    pub k: u32,
    pub group: Group,
}

/// The paths of one navigation run, for Figs. 9 and 10.
#[derive(Debug, Clone)]
pub struct NavPicture {
    pub leader: String,
    pub seed: u64,
    pub world: folder::World,
    pub traj: folder::Trajectories,
    pub arrival: Option<u32>,
    pub steps: u32,
}

/// Everything the report reads.
#[derive(Debug, Clone)]
pub struct Experiments {
    pub root: PathBuf,
    /// `[map][strategy]`, in the order of [`MAPS`] and [`STRATEGIES`].
    pub maps: Vec<[Option<Group>; 2]>,
    pub fig7: Option<Fig7>,
    /// Sorted by strategy (pheromone first), then K.
    pub losses: Vec<Loss>,
    /// In the order of [`LEADERS`].
    pub nav: [Option<Group>; 2],
    /// The first seed both leaders ran (or the first of the one that ran), in the order of
    /// [`LEADERS`].
    pub nav_pictures: Vec<NavPicture>,
    /// `nav-study/study.csv` (`orchestrator nav-study --out DIR/nav-study`), if there is one.
    pub nav_study: Option<Vec<crate::analysis::nav_study::StudyRow>>,
    /// `nav-study/example.json`, if there is one.
    pub nav_example: Option<crate::analysis::nav_study::Example>,
}

/// Read every experiment under `root`.
pub fn load(root: &Path) -> Result<Experiments, ReportError> {
    if !root.is_dir() {
        return Err(ReportError::NotADir(root.to_path_buf()));
    }
    let mut maps = Vec::new();
    for m in MAPS {
        let p = load_group(root, &map_folder(m, "pheromone"), Expect::Strategy("pheromone"))?;
        let e = load_group(root, &map_folder(m, "exhaustive"), Expect::Strategy("exhaustive"))?;
        maps.push([p, e]);
    }
    let fig7 = load_fig7(&root.join(FIG7))?;
    let mut losses = Vec::new();
    let rdir = root.join(ROBUSTNESS);
    if rdir.is_dir() {
        let mut names: Vec<String> = std::fs::read_dir(&rdir)
            .map_err(|e| FolderError::Io { path: rdir.clone(), source: e })?
            .flatten()
            .filter(|e| e.path().is_dir())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        for n in names {
            let parsed = n.rsplit_once("-lose-").and_then(|(s, k)| Some((s.to_string(), k.parse::<u32>().ok()?)));
            let Some((strategy, k)) = parsed.filter(|(s, _)| STRATEGIES.contains(&s.as_str())) else {
                return Err(ReportError::Inconsistent {
                    folder: rdir.join(&n),
                    reason: "not an experiment folder: robustness folders are named <pheromone|exhaustive>-lose-<K>".into(),
                });
            };
            if let Some(group) = load_group(root, &format!("{ROBUSTNESS}/{n}"), Expect::Lost(&strategy, k))? {
                losses.push(Loss { strategy, k, group });
            }
        }
        losses.sort_by_key(|l| (STRATEGIES.iter().position(|s| *s == l.strategy), l.k));
    }
    let nav = [
        load_group(root, &nav_folder(LEADERS[0]), Expect::Leader(LEADERS[0]))?,
        load_group(root, &nav_folder(LEADERS[1]), Expect::Leader(LEADERS[1]))?,
    ];
    let nav_pictures = nav_pictures(&nav)?;
    let study = root.join(NAV_STUDY).join("study.csv");
    let nav_study = if study.exists() { Some(crate::analysis::nav_study::read_study(&study)?) } else { None };
    let example = root.join(NAV_STUDY).join("example.json");
    let nav_example = if example.exists() { Some(crate::analysis::nav_study::read_example(&example)?) } else { None };
    let e = Experiments { root: root.to_path_buf(), maps, fig7, losses, nav, nav_pictures, nav_study, nav_example };
    let any = e.maps.iter().flatten().any(Option::is_some)
        || e.fig7.is_some()
        || !e.losses.is_empty()
        || e.nav.iter().any(Option::is_some)
        || e.nav_study.is_some();
    if !any {
        return Err(ReportError::Empty(root.to_path_buf()));
    }
    Ok(e)
}

fn nav_pictures(nav: &[Option<Group>; 2]) -> Result<Vec<NavPicture>, ReportError> {
    let seed = match nav {
        [Some(a), Some(b)] => a.seeds().into_iter().find(|x| b.seeds().contains(x)),
        [Some(a), None] | [None, Some(a)] => a.seeds().first().copied(),
        [None, None] => None,
    };
    let mut v = Vec::new();
    for (l, g) in LEADERS.iter().zip(nav) {
        let Some(run) = g.as_ref().and_then(|g| g.runs.iter().find(|r| Some(r.summary.seed) == seed)) else { continue };
        v.push(NavPicture {
            leader: l.to_string(),
            seed: run.summary.seed,
            traj: folder::read_trajectories(&run.dir, &folder::read_world(&run.dir)?)?,
            world: folder::read_world(&run.dir)?,
            arrival: run.summary.leader_arrival(),
            steps: run.summary.steps,
        });
    }
    Ok(v)
}

fn load_fig7(dir: &Path) -> Result<Option<Fig7>, ReportError> {
    if !dir.join("summary.json").exists() {
        return Ok(None);
    }
    let run = load_run(dir)?;
    let world = folder::read_world(dir)?;
    let traj = folder::read_trajectories(dir, &world)?;
    let events = folder::read_events(dir)?;
    let lambdas = folder::read_lambdas(dir)?;
    let dumps = folder::field_steps(dir)?;
    let (a, b) = fig7_steps_of(&run.summary, &events);
    let read = |s: Option<u32>| -> Result<Option<folder::Fields>, ReportError> {
        match s {
            Some(s) if dumps.contains(&s) => Ok(Some(folder::read_fields(dir, s, world.width, world.height)?)),
            _ => Ok(None),
        }
    };
    let (found, revisit) = (read(a)?, read(b)?);
    Ok(Some(Fig7 { run, world, traj, events, lambdas, found, revisit }))
}

/// How many targets have their revisit signal on at `step` (after it): signalled at or
/// before `step`, not yet revisited.
pub fn signals_on(events: &folder::Events, step: u32) -> usize {
    let mut on = std::collections::BTreeMap::new();
    let mut all: Vec<(u32, u8, u32)> =
        events.signals.iter().map(|&(s, t)| (s, 1, t)).chain(events.revisits.iter().map(|&(s, t, _)| (s, 0, t))).collect();
    all.sort_unstable();
    for (s, kind, t) in all {
        if s > step {
            break;
        }
        if kind == 1 {
            on.insert(t, ());
        } else {
            on.remove(&t);
        }
    }
    on.len()
}

/// The two steps of Fig. 7: the step at which all targets are first found (7a, 7b), and a
/// step with the most revisit signals on at once (7c, 7d): the last step of the first
/// stretch with that many on, when their target pheromone has built up longest.
pub fn fig7_steps_of(s: &Summary, events: &folder::Events) -> (Option<u32>, Option<u32>) {
    let mut changes: Vec<u32> = events.signals.iter().map(|e| e.0).chain(events.revisits.iter().map(|e| e.0)).collect();
    changes.sort_unstable();
    changes.dedup();
    // the count only changes at these steps; a stretch with count c runs from one change to
    // the step before the next
    let mut best: Option<(usize, u32)> = None;
    for (i, &c) in changes.iter().enumerate() {
        let n = signals_on(events, c);
        let end = changes.get(i + 1).map_or(s.steps, |&next| next - 1).max(c);
        if n > 0 && best.is_none_or(|(m, _)| n > m) {
            best = Some((n, end));
        }
    }
    (s.first_all_found_step, best.map(|b| b.1))
}

/// `orchestrator fig7-steps RUN_DIR`: the `--dump-fields` of the Fig. 7 run, `A,B` (or `A`).
pub fn fig7_steps(dir: &Path) -> Result<String, ReportError> {
    folder::check_complete(dir)?;
    let s = folder::read_summary(dir)?;
    let ev = folder::read_events(dir)?;
    match fig7_steps_of(&s, &ev) {
        (Some(a), Some(b)) if b != a => Ok(format!("{a},{b}")),
        (Some(a), _) => Ok(a.to_string()),
        (None, _) => Err(ReportError::Inconsistent {
            folder: dir.to_path_buf(),
            reason: format!("the run never found all {} targets, so Fig. 7 has no step to show", s.targets),
        }),
    }
}

/// Write `root/REPORT.md` and `root/figures/*.png` and `*.svg`; returns the report's path.
pub fn write_report(root: &Path) -> Result<PathBuf, ReportError> {
    let e = load(root)?;
    let (md, figures) = sections::render(&e);
    let fdir = root.join("figures");
    if fdir.exists() {
        std::fs::remove_dir_all(&fdir).map_err(|er| ReportError::Write { path: fdir.clone(), source: er })?;
    }
    std::fs::create_dir_all(&fdir).map_err(|er| ReportError::Write { path: fdir.clone(), source: er })?;
    for (name, canvas) in &figures {
        crate::analysis::run_plots::save(canvas, &fdir, name)?;
    }
    let p = root.join("REPORT.md");
    std::fs::write(&p, md).map_err(|er| ReportError::Write { path: p.clone(), source: er })?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(steps: u32, all: Option<u32>) -> Summary {
        serde_json::from_value(serde_json::json!({
            "scenario": "paper-50", "seed": 1, "strategy": "pheromone", "steps": steps, "uavs": 8, "targets": 5,
            "targets_found": 5, "first_all_found_step": all, "coverage": 1.0, "revisits": 0,
            "revisit_response": {"mean": null, "median": null, "all": []}
        }))
        .unwrap()
    }

    #[test]
    fn signals_count_from_signal_to_revisit() {
        let ev = folder::Events {
            signals: vec![(600, 0), (610, 1), (640, 2)],
            revisits: vec![(620, 0, 20), (700, 1, 90)],
            ..Default::default()
        };
        assert_eq!(signals_on(&ev, 599), 0);
        assert_eq!(signals_on(&ev, 600), 1);
        assert_eq!(signals_on(&ev, 615), 2);
        assert_eq!(signals_on(&ev, 620), 1, "revisited at 620: off at 620");
        assert_eq!(signals_on(&ev, 650), 2);
        assert_eq!(signals_on(&ev, 700), 1);
    }

    #[test]
    fn fig7_picks_the_end_of_the_first_busiest_stretch() {
        // two on from 610 to 619, then one, then two again from 640 to 699
        let ev = folder::Events {
            signals: vec![(600, 0), (610, 1), (640, 2)],
            revisits: vec![(620, 0, 20), (700, 1, 90)],
            ..Default::default()
        };
        assert_eq!(fig7_steps_of(&summary(3000, Some(105)), &ev), (Some(105), Some(619)));
        // a signal still on at the end of the run: its stretch ends at the last step
        let ev = folder::Events { signals: vec![(600, 0)], ..Default::default() };
        assert_eq!(fig7_steps_of(&summary(800, Some(90)), &ev), (Some(90), Some(800)));
        assert_eq!(fig7_steps_of(&summary(800, None), &folder::Events::default()), (None, None));
    }
}
