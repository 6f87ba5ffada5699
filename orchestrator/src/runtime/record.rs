//! The run folder (MODEL-NOTES, "Run folder"): merging the place agents' step reports into
//! one canonical record per step, and writing it.
//!
//! Everything written here is a function of the scenario, the seed and the steps asked for;
//! wall-clock and execution details go only under `"runtime"` in `summary.json` and in
//! `agents.json`, so in-process and multi-process runs give identical files.

use anyhow::{bail, Context, Result};
use msgs::{CellFields, Event, Move, Scenario, StepReport, Tiling, UavState};
use serde_json::json;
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
}

/// Make `dir` ready for a run: create it, or refuse a non-empty one unless `force`.
pub fn prepare_dir(dir: &Path, force: bool) -> Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            bail!("output {} exists and is not a folder", dir.display());
        }
        let non_empty = fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?.next().is_some();
        if non_empty {
            if !force {
                bail!("output folder {} is not empty; pass --force to overwrite it", dir.display());
            }
            for name in ["world.json", "trajectories.csv", "events.jsonl", "metrics.csv", "summary.json", "agents.json", "scenario.toml"] {
                let p = dir.join(name);
                if p.exists() {
                    fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
                }
            }
            for sub in ["fields", "fields-nav", "plots"] {
                let f = dir.join(sub);
                if f.exists() {
                    fs::remove_dir_all(&f).with_context(|| format!("removing {}", f.display()))?;
                }
            }
        }
    }
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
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
        let world = json!({
            "width": scenario.width,
            "height": scenario.height,
            "obstacles": obstacles,
            "obstacle_areas": scenario.obstacle_areas().iter().map(|o| json!({"x": o.x, "y": o.y, "w": o.w, "h": o.h})).collect::<Vec<_>>(),
            "targets": scenario.targets.iter().enumerate().map(|(i, t)| json!({"id": i, "x": t[0], "y": t[1]})).collect::<Vec<_>>(),
            "uavs": starts.iter().map(|u| json!({"id": u.uav, "x": u.cell.x, "y": u.cell.y, "heading": u.heading.name()})).collect::<Vec<_>>(),
            "free_cells": free_total,
            "scenario": scenario.name,
            "seed": scenario.seed,
            "sd": scenario.sd,
            "period": scenario.period,
        });
        let mut world = world;
        if scenario.navigates() {
            let r = scenario.region();
            let c = scenario.region_centre();
            world["target_region"] = json!({"x": r.x0, "y": r.y0, "w": r.w, "h": r.h, "centre": [c.x, c.y]});
            world["leader"] = json!(0);
            world["leader_mode"] = json!(scenario.leader.name());
        }
        write_file(&dir.join("world.json"), &(serde_json::to_string_pretty(&world)? + "\n"))?;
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
        })
    }

    /// Append one merged step.
    pub fn step(&mut self, r: &StepRecord) -> Result<()> {
        let t = r.step;
        for m in &r.moves {
            match m.nav {
                // navigating: the continuous position (it lies in cell `to`)
                Some(n) => writeln!(self.traj, "{t},{},{},{},{},{}", m.uav, n.pos.x, n.pos.y, m.heading.name(), m.mode.name())?,
                None => writeln!(self.traj, "{t},{},{},{},{},{}", m.uav, m.to.x, m.to.y, m.heading.name(), m.mode.name())?,
            }
        }
        for e in &r.events {
            let line = match *e {
                Event::ObstacleMarked { uav, cell } => {
                    self.tally.obstacles_marked += 1;
                    format!("{{\"step\":{t},\"event\":\"obstacle_marked\",\"x\":{},\"y\":{},\"uav\":{uav}}}", cell.x, cell.y)
                }
                Event::TargetFound { target, uav } => {
                    self.tally.found_at[target as usize] = Some(t);
                    format!("{{\"step\":{t},\"event\":\"target_found\",\"target\":{target},\"uav\":{uav}}}")
                }
                Event::TargetRevisited { target, uav, response } => {
                    self.tally.responses.push(response);
                    format!("{{\"step\":{t},\"event\":\"target_revisited\",\"target\":{target},\"uav\":{uav},\"response\":{response}}}")
                }
                Event::RevisitSignal { target } => {
                    self.tally.signals += 1;
                    format!("{{\"step\":{t},\"event\":\"revisit_signal\",\"target\":{target}}}")
                }
                Event::LeaderArrived { uav } => {
                    self.tally.leader_arrival.get_or_insert(t);
                    format!("{{\"step\":{t},\"event\":\"leader_arrived\",\"uav\":{uav}}}")
                }
            };
            writeln!(self.events, "{line}")?;
        }
        let coverage = r.covered_free as f64 / self.free_total.max(1) as f64;
        writeln!(self.metrics, "{t},{},{coverage},{},{}", r.found, r.covered_free, self.tally.responses.len())?;
        if r.found as usize == self.scenario.targets.len() && self.tally.first_all_found.is_none() {
            self.tally.first_all_found = Some(t);
        }
        self.tally.last_coverage = coverage;
        self.tally.last_found = r.found;
        self.tally.steps_done = t;
        self.tally.dropped = self.tally.dropped.max(r.dropped);
        if let Some(f) = &r.fields {
            self.write_fields(t, f)?;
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
    pub fn note_event(&mut self, line: &serde_json::Value) -> Result<()> {
        writeln!(self.events, "{line}")?;
        Ok(())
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
    pub fn finish(mut self, runtime: serde_json::Value) -> Result<serde_json::Value> {
        self.traj.flush()?;
        self.events.flush()?;
        self.metrics.flush()?;
        let tl = &self.tally;
        let mut sorted = tl.responses.clone();
        sorted.sort_unstable();
        let mean = if sorted.is_empty() { None } else { Some(sorted.iter().map(|&v| v as f64).sum::<f64>() / sorted.len() as f64) };
        let median = if sorted.is_empty() {
            None
        } else if sorted.len() % 2 == 1 {
            Some(sorted[sorted.len() / 2] as f64)
        } else {
            Some((sorted[sorted.len() / 2 - 1] as f64 + sorted[sorted.len() / 2] as f64) / 2.0)
        };
        let summary = json!({
            "scenario": self.scenario.name,
            "seed": self.scenario.seed,
            "strategy": match self.scenario.strategy { msgs::Strategy::Pheromone => "pheromone", msgs::Strategy::Exhaustive => "exhaustive" },
            "steps": tl.steps_done,
            "uavs": self.scenario.n_uavs(),
            "targets": self.scenario.targets.len(),
            "targets_found": tl.last_found,
            "first_found_step": tl.found_at,
            "first_all_found_step": tl.first_all_found,
            "coverage": tl.last_coverage,
            "free_cells": self.free_total,
            "obstacles_marked": tl.obstacles_marked,
            "revisit_signals": tl.signals,
            "revisits": tl.responses.len(),
            "revisit_response": {
                "mean": mean,
                "median": median,
                "min": sorted.first(),
                "max": sorted.last(),
                "all": tl.responses,
            },
            "runtime": runtime,
        });
        let mut summary = summary;
        if let Some((step, uavs)) = &tl.planned_loss {
            summary["lost"] = json!({"after_step": step, "uavs": uavs});
        }
        if self.scenario.navigates() {
            summary["mission"] = json!("navigate");
            summary["leader"] = json!(self.scenario.leader.name());
            summary["leader_arrival_step"] = json!(tl.leader_arrival);
        }
        write_file(&self.dir.join("summary.json"), &(serde_json::to_string_pretty(&summary)? + "\n"))?;
        Ok(summary)
    }
}

fn write_file(p: &Path, s: &str) -> Result<()> {
    fs::write(p, s).with_context(|| format!("writing {}", p.display()))
}
