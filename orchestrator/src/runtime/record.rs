//! The run folder (MODEL-NOTES, "Run folder"): merging the place agents' step reports into
//! one canonical record per step, and writing it.
//!
//! Everything written here is a function of the scenario, the seed and the steps asked for;
//! wall-clock and execution details go only under `"runtime"` in `summary.json` and in
//! `agents.json`, so in-process and multi-process runs give identical files.

use crate::schema;
use anyhow::{Context, Result};
use msgs::{CellFields, Event, Move, Scenario, StepReport, Tiling, UavState};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// One step, merged over all tiles.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    pub step: u32,
    pub moves: Vec<Move>,
    pub events: Vec<Event>,
    pub covered_free: u32,
    pub found: u32,
    /// The whole map's fields in row-major order, at dump steps.
    pub fields: Option<Vec<CellFields>>,
    pub dropped: u32,
}

/// Merge the reports of every tile for one step into canonical order: moves by UAV id,
/// events by [`Event::order_key`], fields by cell.
pub fn merge(step: u32, reports: Vec<StepReport>, tiling: &Tiling, scenario: &Scenario) -> StepRecord {
    let mut moves = Vec::new();
    let mut events = Vec::new();
    let (mut covered, mut found, mut dropped) = (0, 0, 0);
    let map = scenario.bounds();
    let any_fields = reports.iter().any(|r| r.fields.is_some());
    let mut fields = any_fields.then(|| vec![CellFields { tau: 0.0, eps: 0.0, sigma: 0.0, nav: 0.0 }; map.area()]);
    for r in reports {
        debug_assert_eq!(r.step, step);
        moves.extend(r.moves);
        events.extend(r.events);
        covered += r.covered_free;
        found += r.found;
        dropped += r.dropped;
        if let (Some(all), Some(f)) = (fields.as_mut(), r.fields) {
            for (c, v) in tiling.rect(r.tile).cells().zip(f) {
                all[map.index(c)] = v;
            }
        }
    }
    moves.sort_by_key(|m| m.uav);
    events.sort_by_key(|e| e.order_key());
    StepRecord { step, moves, events, covered_free: covered, found, fields, dropped }
}

/// Headline figures gathered while recording.
#[derive(Debug, Default, Clone)]
struct Tally {
    found_at: Vec<Option<u32>>,
    first_all_found: Option<u32>,
    responses: Vec<u32>,
    obstacles_marked: u32,
    signals: u32,
    last_coverage: f64,
    last_found: u32,
    steps_done: u32,
    dropped: u32,
    leader_arrival: Option<u32>,
    planned_loss: Option<(u32, Vec<u16>)>,
}

/// Writes one run folder.
pub struct Recorder {
    dir: PathBuf,
    scenario: Scenario,
    free_total: u32,
    traj: BufWriter<File>,
    events: BufWriter<File>,
    metrics: BufWriter<File>,
    tally: Tally,
    /// `None`: every step that comes with fields is a dump ([`Recorder::plan_fields`]).
    csv_steps: Option<Vec<u32>>,
    frames: Option<(Vec<u32>, crate::frames::FrameWriter)>,
}

/// Why a run may not write into its `--out` folder: bad input (it comes as a
/// [`msgs::exit::BadInput`], exit 2), nothing touched.
#[derive(Debug, thiserror::Error)]
pub enum FolderRefused {
    #[error("output {0} exists and is not a folder")]
    NotAFolder(PathBuf),
    #[error("output folder {0} is in use by another run (it holds the lock {1})")]
    InUse(PathBuf, String),
    #[error("output folder {0} is not empty; pass --force to overwrite it")]
    NotEmpty(PathBuf),
    #[error("--force: {0} is not a run folder (no world.json); refusing to delete anything in it")]
    NotARunFolder(PathBuf),
    #[error("output folder {0}: {1}")]
    Unwritable(PathBuf, String),
}

/// An error making or locking the output folder: the user's input (a path through a file,
/// a read-only or foreign folder) unless the machine itself failed (a full disk, say).
fn output_error(dir: &Path, what: &str, e: std::io::Error) -> anyhow::Error {
    use std::io::ErrorKind as K;
    let users = matches!(
        e.kind(),
        K::NotADirectory | K::PermissionDenied | K::ReadOnlyFilesystem | K::NotFound | K::AlreadyExists | K::InvalidInput
    );
    if users {
        refuse(FolderRefused::Unwritable(dir.to_path_buf(), format!("cannot be {what} ({e})")))
    } else {
        anyhow::Error::new(e).context(format!("{what} {}", dir.display()))
    }
}

/// The files and folders a run writes, which `--force` removes.
const RUN_FILES: [&str; 9] = [
    "world.json",
    "trajectories.csv",
    "events.jsonl",
    "metrics.csv",
    "summary.json",
    "agents.json",
    "scenario.toml",
    "view.html",
    crate::frames::FILE,
];
const RUN_DIRS: [&str; 3] = ["fields", "fields-nav", "plots"];

/// A run's hold on its `--out` folder, from before the folder is checked until its last file
/// ([`Claim::complete`]): an exclusive `flock` on `DIR/.swarm-lock` (the kernel releases it if
/// the run dies), so two runs started together into one folder never mix; the second is
/// refused. Dropping it removes the lock file.
#[derive(Debug)]
pub struct Claim {
    dir: PathBuf,
    _lock: File,
}

/// A refusal as the bad input it is.
fn refuse(why: FolderRefused) -> anyhow::Error {
    msgs::exit::BadInput::new(why).into()
}

/// Claim `dir` for a run: create it, or refuse a non-empty one unless `force`, and with
/// `force` refuse one that is not a run folder (no `world.json`) rather than delete in it.
pub fn claim_dir(dir: &Path, force: bool) -> Result<Claim> {
    if dir.exists() && !dir.is_dir() {
        return Err(refuse(FolderRefused::NotAFolder(dir.to_path_buf())));
    }
    fs::create_dir_all(dir).map_err(|e| output_error(dir, "made", e))?;
    let lock_path = dir.join(schema::LOCK);
    let lock = File::options().create(true).write(true).truncate(false).open(&lock_path).map_err(|e| output_error(dir, "written", e))?;
    match lock.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => return Err(refuse(FolderRefused::InUse(dir.to_path_buf(), schema::LOCK.into()))),
        Err(std::fs::TryLockError::Error(e)) => return Err(e).with_context(|| format!("locking {}", lock_path.display())),
    }
    let claim = Claim { dir: dir.to_path_buf(), _lock: lock };
    let mut others = fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
    let non_empty = others.any(|e| e.map(|e| e.file_name() != schema::LOCK).unwrap_or(true));
    if non_empty {
        if !force {
            return Err(refuse(FolderRefused::NotEmpty(dir.to_path_buf())));
        }
        if !dir.join("world.json").is_file() {
            return Err(refuse(FolderRefused::NotARunFolder(dir.to_path_buf())));
        }
        // the marker first: from here on the folder is incomplete
        for name in std::iter::once(schema::COMPLETE).chain(RUN_FILES) {
            let p = dir.join(name);
            if p.exists() {
                fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
            }
        }
        for sub in RUN_DIRS {
            let f = dir.join(sub);
            if f.exists() {
                fs::remove_dir_all(&f).with_context(|| format!("removing {}", f.display()))?;
            }
        }
    }
    Ok(claim)
}

impl Claim {
    /// The folder is complete: write `complete.json` (aside, then renamed: never half a file)
    /// and release the folder. Call it after the folder's last file.
    pub fn complete(self) -> Result<()> {
        Ok(schema::mark_complete(&self.dir)?)
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        let _ = fs::remove_file(self.dir.join(schema::LOCK));
    }
}

/// [`schema::write_atomically`].
pub fn write_atomically(p: &Path, s: &str) -> Result<()> {
    Ok(schema::write_atomically(p, s)?)
}

fn create(dir: &Path, name: &str) -> Result<BufWriter<File>> {
    let p = dir.join(name);
    Ok(BufWriter::new(File::create(&p).with_context(|| format!("creating {}", p.display()))?))
}

impl Recorder {
    /// Start the run folder in `dir` (already prepared): `world.json`, `scenario.toml`,
    /// the file headers and step 0.
    pub fn create(dir: &Path, scenario: &Scenario, starts: &[UavState]) -> Result<Recorder> {
        let mask = scenario.obstacle_mask();
        let map = scenario.bounds();
        let free_total = mask.iter().filter(|o| !**o).count() as u32;
        let obstacles: Vec<[i32; 2]> = map.cells().filter(|&c| mask[map.index(c)]).map(|c| [c.x, c.y]).collect();
        let navigates = scenario.navigates();
        let world = schema::World {
            free_cells: Some(free_total),
            height: scenario.height,
            leader: navigates.then_some(0),
            leader_mode: navigates.then(|| scenario.leader.name().to_string()),
            obstacle_areas: scenario.obstacle_areas().iter().map(|o| schema::Area { h: o.h, w: o.w, x: o.x, y: o.y }).collect(),
            obstacles,
            period: Some(scenario.period),
            scenario: Some(scenario.name.clone()),
            sd: Some(scenario.sd),
            seed: Some(scenario.seed),
            target_region: navigates.then(|| {
                let (r, c) = (scenario.region(), scenario.region_centre());
                schema::Region { centre: [c.x, c.y], h: r.h, w: r.w, x: r.x0, y: r.y0 }
            }),
            targets: scenario.targets.iter().enumerate().map(|(i, t)| schema::Target { id: i as u32, x: t[0], y: t[1] }).collect(),
            uavs: starts
                .iter()
                .map(|u| schema::Start { heading: u.heading.name().to_string(), id: u.uav.into(), x: u.cell.x, y: u.cell.y })
                .collect(),
            width: scenario.width,
        };
        write_file(&dir.join("world.json"), &schema::pretty(&world))?;
        write_file(&dir.join("scenario.toml"), &scenario.to_toml())?;
        fs::create_dir_all(dir.join("fields")).with_context(|| format!("creating {}/fields", dir.display()))?;
        if scenario.navigates() {
            fs::create_dir_all(dir.join("fields-nav")).with_context(|| format!("creating {}/fields-nav", dir.display()))?;
        }
        let mut traj = create(dir, "trajectories.csv")?;
        writeln!(traj, "step,uav,x,y,heading,mode")?;
        for u in starts {
            writeln!(traj, "0,{},{},{},{},start", u.uav, u.cell.x, u.cell.y, u.heading.name())?;
        }
        let events = create(dir, "events.jsonl")?;
        let mut metrics = create(dir, "metrics.csv")?;
        writeln!(metrics, "step,targets_found,coverage,covered_cells,revisits")?;
        Ok(Recorder {
            dir: dir.to_path_buf(),
            scenario: scenario.clone(),
            free_total,
            traj,
            events,
            metrics,
            tally: Tally { found_at: vec![None; scenario.targets.len()], ..Default::default() },
            csv_steps: None,
            frames: None,
        })
    }

    /// Append one merged step. A failed write (a full disk) names the file.
    pub fn step(&mut self, r: &StepRecord) -> Result<()> {
        let t = r.step;
        let traj = &mut self.traj;
        let lines = r.moves.iter().try_for_each(|m| match m.nav {
            // navigating: the continuous position (it lies in cell `to`)
            Some(n) => writeln!(traj, "{t},{},{},{},{},{}", m.uav, n.pos.x, n.pos.y, m.heading.name(), m.mode.name()),
            None => writeln!(traj, "{t},{},{},{},{},{}", m.uav, m.to.x, m.to.y, m.heading.name(), m.mode.name()),
        });
        lines.with_context(|| self.writing("trajectories.csv"))?;
        for e in &r.events {
            match *e {
                Event::ObstacleMarked { .. } => self.tally.obstacles_marked += 1,
                Event::TargetFound { target, .. } => self.tally.found_at[target as usize] = Some(t),
                Event::TargetRevisited { response, .. } => self.tally.responses.push(response),
                Event::RevisitSignal { .. } => self.tally.signals += 1,
                Event::LeaderArrived { .. } => {
                    self.tally.leader_arrival.get_or_insert(t);
                }
            }
            let line = schema::line(&schema::EventLine { step: t, event: e.into() });
            writeln!(self.events, "{line}").with_context(|| self.writing("events.jsonl"))?;
        }
        let coverage = r.covered_free as f64 / self.free_total.max(1) as f64;
        writeln!(self.metrics, "{t},{},{coverage},{},{}", r.found, r.covered_free, self.tally.responses.len())
            .with_context(|| self.writing("metrics.csv"))?;
        if r.found as usize == self.scenario.targets.len() && self.tally.first_all_found.is_none() {
            self.tally.first_all_found = Some(t);
        }
        self.tally.last_coverage = coverage;
        self.tally.last_found = r.found;
        self.tally.steps_done = t;
        self.tally.dropped = self.tally.dropped.max(r.dropped);
        if let Some(f) = &r.fields {
            if self.csv_steps.as_ref().is_none_or(|d| d.binary_search(&t).is_ok()) {
                self.write_fields(t, f)?;
            }
            if let Some((_, w)) = self.frames.as_mut().filter(|(s, _)| s.binary_search(&t).is_ok()) {
                let pushed = w.push(t, f);
                pushed.with_context(|| format!("writing {}", self.dir.join(crate::frames::FILE).display()))?;
            }
        }
        Ok(())
    }

    /// "writing DIR/NAME", for an error.
    fn writing(&self, name: &str) -> String {
        format!("writing {}", self.dir.join(name).display())
    }

    /// Which steps that come with fields are written as `fields/` CSV files (`dumps`) and
    /// which as the page's frames (`frames`, into [`crate::frames::FILE`]); a step may be both.
    pub fn plan_fields(&mut self, dumps: &[u32], frames: &[u32]) -> Result<()> {
        self.csv_steps = Some(dumps.to_vec());
        if !frames.is_empty() {
            let (w, h, nav) = (self.scenario.width, self.scenario.height, self.scenario.navigates());
            let writer = crate::frames::FrameWriter::create(&self.dir, w, h, nav).with_context(|| self.writing(crate::frames::FILE))?;
            self.frames = Some((frames.to_vec(), writer));
        }
        Ok(())
    }

    /// A planned failure: `uavs` are lost after step `step` (recorded in `summary.json`).
    pub fn plan_loss(&mut self, step: u32, uavs: &[u16]) {
        if !uavs.is_empty() {
            self.tally.planned_loss = Some((step, uavs.to_vec()));
        }
    }

    /// Append a line to `events.jsonl` that is not a model event (fault events).
    pub fn note_event(&mut self, fault: &schema::FaultLine) -> Result<()> {
        writeln!(self.events, "{}", schema::line(fault)).with_context(|| self.writing("events.jsonl"))
    }

    fn write_fields(&self, t: u32, f: &[CellFields]) -> Result<()> {
        let map = self.scenario.bounds();
        let mut s = String::with_capacity(f.len() * 48);
        s.push_str("x,y,target,obstacle,path\n");
        use std::fmt::Write as _;
        for (c, v) in map.cells().zip(f) {
            let _ = writeln!(s, "{},{},{},{},{}", c.x, c.y, v.tau, v.eps, v.sigma);
        }
        write_file(&self.dir.join(format!("fields/step_{t:06}.csv")), &s)?;
        if self.scenario.navigates() {
            let mut n = String::with_capacity(f.len() * 24);
            n.push_str("x,y,nav\n");
            for (c, v) in map.cells().zip(f) {
                let _ = writeln!(n, "{},{},{}", c.x, c.y, v.nav);
            }
            write_file(&self.dir.join(format!("fields-nav/step_{t:06}.csv")), &n)?;
        }
        Ok(())
    }

    /// Flush everything and write `summary.json`. `runtime` holds the wall-clock and
    /// execution details (the only part that may differ between equivalent runs).
    pub fn finish(mut self, runtime: schema::Runtime) -> Result<schema::Summary> {
        for (w, name) in [(&mut self.traj, "trajectories.csv"), (&mut self.events, "events.jsonl"), (&mut self.metrics, "metrics.csv")] {
            w.flush().with_context(|| format!("writing {}", self.dir.join(name).display()))?;
        }
        if let Some((_, w)) = self.frames.take() {
            w.finish().with_context(|| self.writing(crate::frames::FILE))?;
        }
        let tl = &self.tally;
        let (sorted, n) = (&mut tl.responses.clone(), tl.responses.len());
        sorted.sort_unstable();
        let navigates = self.scenario.navigates();
        let summary = schema::Summary {
            coverage: tl.last_coverage,
            first_all_found_step: tl.first_all_found,
            first_found_step: tl.found_at.clone(),
            free_cells: self.free_total,
            leader: navigates.then(|| self.scenario.leader.name().to_string()),
            leader_arrival_step: navigates.then_some(tl.leader_arrival),
            lost: tl
                .planned_loss
                .as_ref()
                .map(|(step, uavs)| schema::Lost { after_step: *step, uavs: uavs.iter().map(|&k| k.into()).collect() }),
            mission: navigates.then(|| "navigate".to_string()),
            obstacles_marked: tl.obstacles_marked,
            revisit_response: schema::Responses {
                all: tl.responses.clone(),
                max: sorted.last().copied(),
                mean: (n > 0).then(|| sorted.iter().map(|&v| v as f64).sum::<f64>() / n as f64),
                median: crate::stats::median_u32(sorted),
                min: sorted.first().copied(),
            },
            revisit_signals: tl.signals,
            revisits: n as u32,
            runtime: Some(runtime),
            scenario: self.scenario.name.clone(),
            seed: self.scenario.seed,
            steps: tl.steps_done,
            strategy: match self.scenario.strategy {
                msgs::Strategy::Pheromone => "pheromone",
                msgs::Strategy::Exhaustive => "exhaustive",
            }
            .to_string(),
            targets: self.scenario.targets.len() as u32,
            targets_found: tl.last_found,
            uavs: self.scenario.n_uavs() as u32,
        };
        write_file(&self.dir.join("summary.json"), &schema::pretty(&summary))?;
        Ok(summary)
    }
}

fn write_file(p: &Path, s: &str) -> Result<()> {
    fs::write(p, s).with_context(|| format!("writing {}", p.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarm-record-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    fn refused(e: &anyhow::Error) -> Option<&FolderRefused> {
        assert_eq!(msgs::exit::exit_code(e.as_ref()), msgs::exit::BAD_INPUT, "{e}");
        e.downcast_ref::<msgs::exit::BadInput>()?.get_ref().downcast_ref::<FolderRefused>()
    }

    /// Issue 11, item 7: the folder is claimed before it is checked; a second claim while the
    /// first holds it is refused, and the claim ends with the marker and no lock file.
    #[test]
    fn a_claimed_folder_is_refused_to_a_second_run() {
        let d = tmp("claim");
        let first = claim_dir(&d, false).unwrap();
        let e = claim_dir(&d, false).unwrap_err();
        assert!(matches!(refused(&e), Some(FolderRefused::InUse(..))), "{e}");
        let e = claim_dir(&d, true).unwrap_err();
        assert!(matches!(refused(&e), Some(FolderRefused::InUse(..))), "{e}");
        first.complete().unwrap();
        assert!(d.join(schema::COMPLETE).exists() && !d.join(schema::LOCK).exists());
        let e = claim_dir(&d, false).unwrap_err();
        assert!(matches!(refused(&e), Some(FolderRefused::NotEmpty(_))), "{e}");
        let _ = fs::remove_dir_all(&d);
    }

    /// Issue 11, item 9: `--force` deletes nothing in a folder that is not a run folder.
    #[test]
    fn force_keeps_a_folder_that_is_not_a_run_folder() {
        let d = tmp("force");
        fs::create_dir_all(d.join("plots")).unwrap();
        fs::write(d.join("plots/mine.png"), "x").unwrap();
        let e = claim_dir(&d, true).unwrap_err();
        assert!(matches!(refused(&e), Some(FolderRefused::NotARunFolder(_))), "{e}");
        assert!(d.join("plots/mine.png").exists());
        fs::write(d.join("world.json"), "{}").unwrap();
        fs::write(d.join(schema::COMPLETE), "{}").unwrap();
        drop(claim_dir(&d, true).unwrap());
        assert!(!d.join("plots").exists() && !d.join("world.json").exists() && !d.join(schema::COMPLETE).exists());
        let _ = fs::remove_dir_all(&d);
    }

    /// Issue 11, item 9: a full disk names the file that could not be written.
    #[test]
    fn a_full_disk_names_the_file() {
        let d = tmp("full");
        let claim = claim_dir(&d, false).unwrap();
        std::os::unix::fs::symlink("/dev/full", d.join("events.jsonl")).unwrap();
        let s = Scenario::load("paper-50").unwrap();
        let mut rec = Recorder::create(&d, &s, &crate::runtime::world::start_states(&s)).unwrap();
        let r = StepRecord {
            step: 1,
            moves: vec![],
            events: vec![Event::RevisitSignal { target: 0 }],
            covered_free: 0,
            found: 0,
            fields: None,
            dropped: 0,
        };
        rec.step(&r).unwrap();
        let rt = schema::InProcessRuntime {
            dropped_messages: 0,
            mode: "in-process".into(),
            steps_per_s: 1.0,
            tiles: "1x1".into(),
            wall_clock_s: 1.0,
        };
        let e = format!("{:#}", rec.finish(schema::Runtime::InProcess(rt)).unwrap_err());
        assert!(e.contains("events.jsonl") && e.contains("No space left"), "{e}");
        drop(claim);
        let _ = fs::remove_dir_all(&d);
    }
}
