//! Reading a run folder back (MODEL-NOTES, "Run folder"), for plots, sweeps and reports.
//!
//! Only the model's own output is read here (`world.json`, `scenario.toml`,
//! `trajectories.csv`, `metrics.csv`, `events.jsonl`, `fields/`, `summary.json`); fault
//! events and `summary.json`'s `"runtime"` are not part of what these readers return, so
//! nothing built on them can differ between equivalent runs. A malformed file is an error
//! that names the file and the line.

use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A run folder that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    #[error("{}: no such file (is {} a run folder?)", path.display(), path.parent().map(|p| p.display().to_string()).unwrap_or_default())]
    Missing { path: PathBuf },
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}: {reason}", path.display())]
    Malformed { path: PathBuf, line: usize, reason: String },
    #[error("{}: an incomplete run folder (no {}: the run was interrupted, failed, or is still being written)", dir.display(), schema::COMPLETE)]
    Incomplete { dir: PathBuf },
}

/// Whether `dir` is a complete run folder: it has `complete.json`, written last.
pub fn is_complete(dir: &Path) -> bool {
    check_complete(dir).is_ok()
}

/// `Ok` for a complete run folder; [`FolderError::Incomplete`] without `complete.json`.
pub fn check_complete(dir: &Path) -> Result<(), FolderError> {
    let path = dir.join(schema::COMPLETE);
    let text = match read(&path) {
        Ok(t) => t,
        Err(FolderError::Missing { .. }) => return Err(FolderError::Incomplete { dir: dir.to_path_buf() }),
        Err(e) => return Err(e),
    };
    let c: schema::Complete = serde_json::from_str(&text).map_err(|e| json_error(&path, e))?;
    if !c.complete {
        return Err(FolderError::Incomplete { dir: dir.to_path_buf() });
    }
    Ok(())
}

fn read(path: &Path) -> Result<String, FolderError> {
    std::fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => FolderError::Missing { path: path.to_path_buf() },
        _ => FolderError::Io { path: path.to_path_buf(), source: e },
    })
}

fn malformed(path: &Path, line: usize, reason: impl Into<String>) -> FolderError {
    FolderError::Malformed { path: path.to_path_buf(), line, reason: reason.into() }
}

fn json_error(path: &Path, e: serde_json::Error) -> FolderError {
    malformed(path, e.line(), e.to_string())
}

use crate::schema::{self, EventLine, FaultLine, ModelEvent};
pub use crate::schema::{Lost, Region, Responses, Start, Summary, Target, World};

impl World {
    /// Row-major (`y` outer) obstacle flags.
    pub fn obstacle_mask(&self) -> Vec<bool> {
        let mut m = vec![false; (self.width.max(0) * self.height.max(0)) as usize];
        for &[x, y] in &self.obstacles {
            if (0..self.width).contains(&x) && (0..self.height).contains(&y) {
                m[(y * self.width + x) as usize] = true;
            }
        }
        m
    }

    /// The map layer of the plots: obstacles, targets, target region.
    pub fn layer(&self) -> crate::analysis::plot::map::MapLayer {
        crate::analysis::plot::map::MapLayer {
            width: self.width,
            height: self.height,
            obstacles: self.obstacle_mask(),
            targets: self.targets.iter().map(|t| (t.id, t.x, t.y)).collect(),
            region: self.target_region.map(|r| crate::analysis::plot::map::Region {
                x: r.x.into(),
                y: r.y.into(),
                w: r.w.into(),
                h: r.h.into(),
                centre: (r.centre[0].into(), r.centre[1].into()),
            }),
        }
    }
}

pub fn read_world(dir: &Path) -> Result<World, FolderError> {
    let path = dir.join("world.json");
    let w: World = serde_json::from_str(&read(&path)?).map_err(|e| json_error(&path, e))?;
    if w.width < 1 || w.height < 1 || (w.width as i64) * (w.height as i64) > 1 << 26 {
        return Err(malformed(&path, 1, format!("map size {}x{} is not usable", w.width, w.height)));
    }
    Ok(w)
}

/// A CSV file split into lines, with the column positions of its header.
struct Csv<'a> {
    path: &'a Path,
    text: String,
    columns: Vec<usize>,
}

impl<'a> Csv<'a> {
    /// Read `path` and find each of `want` in its header line.
    fn open(path: &'a Path, want: &[&str]) -> Result<Csv<'a>, FolderError> {
        let text = read(path)?;
        let header = text.lines().next().ok_or_else(|| malformed(path, 1, "empty file: no header"))?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let columns = want
            .iter()
            .map(|w| names.iter().position(|n| n == w).ok_or_else(|| malformed(path, 1, format!("header `{header}` has no column `{w}`"))))
            .collect::<Result<_, _>>()?;
        Ok(Csv { path, text, columns })
    }

    /// Every data line as `(line number, fields of the wanted columns)`.
    fn rows(&self) -> impl Iterator<Item = Result<(usize, Vec<&str>), FolderError>> + '_ {
        let need = self.columns.iter().copied().max().unwrap_or(0);
        self.text.lines().enumerate().skip(1).filter(|(_, l)| !l.trim().is_empty()).map(move |(i, l)| {
            let f: Vec<&str> = l.split(',').collect();
            if f.len() <= need {
                return Err(malformed(self.path, i + 1, format!("{} fields, expected at least {}: `{l}`", f.len(), need + 1)));
            }
            Ok((i + 1, self.columns.iter().map(|&c| f[c].trim()).collect()))
        })
    }

    fn parse<T: std::str::FromStr>(&self, line: usize, name: &str, v: &str) -> Result<T, FolderError> {
        v.parse().map_err(|_| malformed(self.path, line, format!("{name} `{v}` is not a valid {}", std::any::type_name::<T>())))
    }

    fn float(&self, line: usize, name: &str, v: &str) -> Result<f64, FolderError> {
        let x: f64 = self.parse(line, name, v)?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(malformed(self.path, line, format!("{name} `{v}` is not finite")))
        }
    }
}

/// One recorded position of a UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub step: u32,
    pub x: f64,
    pub y: f64,
    /// Index into [`Trajectories::modes`].
    pub mode: u16,
}

/// `trajectories.csv`, one path per UAV in id order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectories {
    /// `paths[k]` are UAV `k`'s points in step order (empty for an id never listed).
    pub paths: Vec<Vec<PathPoint>>,
    /// Every mode name met, in order of first appearance.
    pub modes: Vec<String>,
}

impl Trajectories {
    pub fn mode_id(&self, name: &str) -> Option<u16> {
        self.modes.iter().position(|m| m == name).map(|i| i as u16)
    }

    /// The last recorded step.
    pub fn last_step(&self) -> u32 {
        self.paths.iter().filter_map(|p| p.last()).map(|p| p.step).max().unwrap_or(0)
    }

    /// UAV `k`'s points up to and including `step`, as map coordinates.
    pub fn upto(&self, k: usize, step: u32) -> Vec<(f64, f64)> {
        self.paths[k].iter().take_while(|p| p.step <= step).map(|p| (p.x, p.y)).collect()
    }

    /// Whether UAV `k` was ever in mode `name` (e.g. `leader`).
    pub fn ever(&self, k: usize, name: &str) -> bool {
        self.mode_id(name).is_some_and(|m| self.paths[k].iter().any(|p| p.mode == m))
    }
}

/// `trajectories.csv` of a run on `world`: every UAV one of the world's (when it lists them),
/// every position on its map, every heading a compass name; else an error naming the line.
pub fn read_trajectories(dir: &Path, world: &World) -> Result<Trajectories, FolderError> {
    let path = dir.join("trajectories.csv");
    let csv = Csv::open(&path, &["step", "uav", "x", "y", "mode", "heading"])?;
    let mut t = Trajectories::default();
    let (w, h) = (f64::from(world.width), f64::from(world.height));
    for row in csv.rows() {
        let (line, f) = row?;
        let step: u32 = csv.parse(line, "step", f[0])?;
        let uav: u16 = csv.parse(line, "uav", f[1])?;
        let (x, y) = (csv.float(line, "x", f[2])?, csv.float(line, "y", f[3])?);
        if !world.uavs.is_empty() && uav as usize >= world.uavs.len() {
            return Err(malformed(
                &path,
                line,
                format!("uav {uav}: world.json has {} UAVs (ids 0..{})", world.uavs.len(), world.uavs.len() - 1),
            ));
        }
        if !(0.0..w).contains(&x) || !(0.0..h).contains(&y) {
            return Err(malformed(&path, line, format!("position ({x}, {y}) is outside the {}x{} map", world.width, world.height)));
        }
        if msgs::Heading::parse(f[5]).is_none() {
            return Err(malformed(&path, line, format!("heading `{}` is not one of E NE N NW W SW S SE", f[5])));
        }
        let mode = match t.modes.iter().position(|m| m == f[4]) {
            Some(i) => i as u16,
            None => {
                t.modes.push(f[4].to_string());
                (t.modes.len() - 1) as u16
            }
        };
        let k = uav as usize;
        if t.paths.len() <= k {
            t.paths.resize_with(k + 1, Vec::new);
        }
        if t.paths[k].last().is_some_and(|p| p.step >= step) {
            return Err(malformed(&path, line, format!("uav {uav} at step {step} after step {}", t.paths[k].last().map_or(0, |p| p.step))));
        }
        t.paths[k].push(PathPoint { step, x, y, mode });
    }
    Ok(t)
}

/// One line of `metrics.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricRow {
    pub step: u32,
    pub targets_found: u32,
    pub coverage: f64,
}

pub fn read_metrics(dir: &Path) -> Result<Vec<MetricRow>, FolderError> {
    let path = dir.join("metrics.csv");
    let csv = Csv::open(&path, &["step", "targets_found", "coverage"])?;
    let mut v: Vec<MetricRow> = Vec::new();
    for row in csv.rows() {
        let (line, f) = row?;
        let r = MetricRow {
            step: csv.parse(line, "step", f[0])?,
            targets_found: csv.parse(line, "targets_found", f[1])?,
            coverage: csv.float(line, "coverage", f[2])?,
        };
        if v.last().is_some_and(|p| p.step >= r.step) {
            return Err(malformed(&path, line, format!("step {} after step {}", r.step, v.last().map_or(0, |p| p.step))));
        }
        v.push(r);
    }
    Ok(v)
}

/// The model events of `events.jsonl` the plots and reports use (fault events are skipped).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Events {
    /// `(step, target)` of every `target_found`.
    pub found: Vec<(u32, u32)>,
    /// `(step, target, response)` of every `target_revisited`, in file order.
    pub revisits: Vec<(u32, u32, u32)>,
    /// `(step, target)` of every `revisit_signal`.
    pub signals: Vec<(u32, u32)>,
    /// `(step, uav)` of `leader_arrived` (navigation runs).
    pub leader_arrived: Option<(u32, u32)>,
}

/// One typed line of `events.jsonl`.
enum Line {
    Model(EventLine),
    Fault(FaultLine),
}

/// Every line of `events.jsonl`, typed: an `agent_*` name is a fault event, any other a model
/// event; an unknown name or a missing or mistyped field is an error naming the line.
fn event_lines(dir: &Path) -> Result<Vec<Line>, FolderError> {
    #[derive(Deserialize)]
    struct Name {
        event: Option<String>,
    }
    let path = dir.join("events.jsonl");
    let text = read(&path)?;
    let mut v = Vec::new();
    for (i, l) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let line = i + 1;
        let name: Name = serde_json::from_str(l).map_err(|e| malformed(&path, line, e.to_string()))?;
        let kind = name.event.ok_or_else(|| malformed(&path, line, "no \"event\" name"))?;
        let bad = |e: serde_json::Error| malformed(&path, line, format!("{kind}: {e}"));
        v.push(if kind.starts_with("agent_") {
            Line::Fault(serde_json::from_str(l).map_err(bad)?)
        } else {
            Line::Model(serde_json::from_str(l).map_err(bad)?)
        });
    }
    Ok(v)
}

pub fn read_events(dir: &Path) -> Result<Events, FolderError> {
    let mut ev = Events::default();
    for l in event_lines(dir)? {
        let Line::Model(EventLine { step, event }) = l else { continue };
        match event {
            ModelEvent::TargetFound { target, .. } => ev.found.push((step, target)),
            ModelEvent::TargetRevisited { target, response, .. } => ev.revisits.push((step, target, response)),
            ModelEvent::RevisitSignal { target } => ev.signals.push((step, target)),
            ModelEvent::LeaderArrived { uav } if ev.leader_arrived.is_none() => ev.leader_arrived = Some((step, uav)),
            _ => {}
        }
    }
    Ok(ev)
}

/// Every line of `events.jsonl` for the replay page (`view.html`), in file order: the model
/// events with all their fields, and, kept apart, the fault events (`agent_*`) with only
/// their step, name and agent (never a pid or a time), which differ between equivalent runs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EventLog {
    pub model: Vec<LoggedEvent>,
    pub faults: Vec<FaultEvent>,
}

/// A model event of `events.jsonl`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoggedEvent {
    Found { step: u32, target: u32, uav: u32 },
    Revisited { step: u32, target: u32, uav: u32, response: u32 },
    Signal { step: u32, target: u32 },
    ObstacleMarked { step: u32, x: i32, y: i32, uav: u32 },
    LeaderArrived { step: u32, uav: u32 },
}

/// A fault event of `events.jsonl` (`agent_died`, `agent_restarted`, `agent_lost`, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultEvent {
    pub step: u32,
    /// The event name, e.g. `agent_died`.
    pub event: String,
    /// e.g. `uav 3` or `place 1_0`.
    pub agent: String,
    /// `agent_restarted`: death to resumed run (ms), as the orchestrator measured it.
    pub recovery_ms: Option<f64>,
}

pub fn read_event_log(dir: &Path) -> Result<EventLog, FolderError> {
    let mut log = EventLog::default();
    for l in event_lines(dir)? {
        match l {
            Line::Model(EventLine { step, event }) => log.model.push(match event {
                ModelEvent::TargetFound { target, uav } => LoggedEvent::Found { step, target, uav },
                ModelEvent::TargetRevisited { target, uav, response } => LoggedEvent::Revisited { step, target, uav, response },
                ModelEvent::RevisitSignal { target } => LoggedEvent::Signal { step, target },
                ModelEvent::ObstacleMarked { x, y, uav } => LoggedEvent::ObstacleMarked { step, x, y, uav },
                ModelEvent::LeaderArrived { uav } => LoggedEvent::LeaderArrived { step, uav },
            }),
            Line::Fault(f) => {
                let recovery_ms = match f.event {
                    schema::Fault::AgentRestarted { recovery_ms, .. } => Some(recovery_ms),
                    _ => None,
                };
                log.faults.push(FaultEvent { step: f.step(), event: f.name().to_string(), agent: f.agent, recovery_ms })
            }
        }
    }
    Ok(log)
}

/// The `heading` column of `trajectories.csv` as [`msgs::Heading`] indices (E = 0, counter-
/// clockwise), per UAV in step order: aligned with [`Trajectories::paths`].
pub fn read_headings(dir: &Path) -> Result<Vec<Vec<u8>>, FolderError> {
    let path = dir.join("trajectories.csv");
    let csv = Csv::open(&path, &["uav", "heading"])?;
    let mut v: Vec<Vec<u8>> = Vec::new();
    for row in csv.rows() {
        let (line, f) = row?;
        let k: u16 = csv.parse(line, "uav", f[0])?;
        let h = msgs::Heading::parse(f[1])
            .ok_or_else(|| malformed(&path, line, format!("heading `{}` is not one of E NE N NW W SW S SE", f[1])))?;
        if v.len() <= k as usize {
            v.resize_with(k as usize + 1, Vec::new);
        }
        v[k as usize].push(h.index());
    }
    Ok(v)
}

/// One `fields/step_NNNNNN.csv`: the three pheromones of every cell, row-major (`y` outer).
#[derive(Debug, Clone, PartialEq)]
pub struct Fields {
    pub step: u32,
    pub target: Vec<f64>,
    pub obstacle: Vec<f64>,
    pub path: Vec<f64>,
}

impl Fields {
    /// Eq. (9) without the costs: `lambda_ta*target + lambda_th*obstacle + lambda_tr*path`.
    pub fn weighted(&self, l: Lambdas) -> Vec<f64> {
        (0..self.target.len()).map(|i| l.ta * self.target[i] + l.th * self.obstacle[i] + l.tr * self.path[i]).collect()
    }
}

/// The steps that have a `fields/step_NNNNNN.csv`, ascending.
pub fn field_steps(dir: &Path) -> Result<Vec<u32>, FolderError> {
    let fdir = dir.join("fields");
    let rd = match std::fs::read_dir(&fdir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(FolderError::Io { path: fdir, source: e }),
    };
    let mut v = Vec::new();
    for e in rd {
        let e = e.map_err(|e| FolderError::Io { path: fdir.clone(), source: e })?;
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(n) = name.strip_prefix("step_").and_then(|n| n.strip_suffix(".csv")) {
            if n.len() == 6 && n.bytes().all(|b| b.is_ascii_digit()) {
                v.push(n.parse().expect("six digits"));
            }
        }
    }
    v.sort_unstable();
    Ok(v)
}

pub fn field_path(dir: &Path, step: u32) -> PathBuf {
    dir.join(format!("fields/step_{step:06}.csv"))
}

/// Read a per-cell CSV of a `width x height` map (columns `x,y,` then `names`): every cell
/// must be there once. Returns one column of values per name, row-major.
fn read_cell_columns(path: &Path, names: &[&str], width: i32, height: i32) -> Result<Vec<Vec<f64>>, FolderError> {
    let header: Vec<&str> = ["x", "y"].iter().chain(names).copied().collect();
    let csv = Csv::open(path, &header)?;
    let n = (width * height) as usize;
    let mut cols = vec![vec![f64::NAN; n]; names.len()];
    let mut seen = vec![false; n];
    for row in csv.rows() {
        let (line, r) = row?;
        let (x, y): (i32, i32) = (csv.parse(line, "x", r[0])?, csv.parse(line, "y", r[1])?);
        if !(0..width).contains(&x) || !(0..height).contains(&y) {
            return Err(malformed(path, line, format!("cell ({x}, {y}) is outside the {width}x{height} map")));
        }
        let i = (y * width + x) as usize;
        if seen[i] {
            return Err(malformed(path, line, format!("cell ({x}, {y}) listed twice")));
        }
        seen[i] = true;
        for (k, name) in names.iter().enumerate() {
            cols[k][i] = csv.float(line, name, r[2 + k])?;
        }
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        let lines = csv.text.lines().count();
        return Err(malformed(path, lines, format!("cell ({}, {}) is missing", i as i32 % width, i as i32 / width)));
    }
    Ok(cols)
}

/// Read the fields of `step` for a `width x height` map; every cell must be there once.
pub fn read_fields(dir: &Path, step: u32, width: i32, height: i32) -> Result<Fields, FolderError> {
    let mut cols = read_cell_columns(&field_path(dir, step), &["target", "obstacle", "path"], width, height)?;
    let (path, obstacle, target) = (cols.pop().expect("3"), cols.pop().expect("3"), cols.pop().expect("3"));
    Ok(Fields { step, target, obstacle, path })
}

/// The guiding field of a navigation run at `step` (`fields-nav/step_NNNNNN.csv`, `x,y,nav`),
/// or `None` if the run wrote none (detection runs).
pub fn read_nav_field(dir: &Path, step: u32, width: i32, height: i32) -> Result<Option<Vec<f64>>, FolderError> {
    let path = dir.join(format!("fields-nav/step_{step:06}.csv"));
    if !path.exists() {
        return Ok(None);
    }
    Ok(read_cell_columns(&path, &["nav"], width, height)?.pop())
}

/// The weights of Eq. (9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambdas {
    pub ta: f64,
    pub th: f64,
    pub tr: f64,
}

/// `scenario.toml` as a plain table (a run folder of any version is readable).
pub fn read_scenario_table(dir: &Path) -> Result<toml::Table, FolderError> {
    let path = dir.join("scenario.toml");
    read(&path)?.parse::<toml::Table>().map_err(|e| {
        let line = e.span().map(|s| read(&path).map(|t| t[..s.start.min(t.len())].lines().count().max(1)).unwrap_or(1)).unwrap_or(1);
        malformed(&path, line, e.message().to_string())
    })
}

/// A number of `scenario.toml` (integers allowed).
pub fn scenario_number(dir: &Path, table: &toml::Table, key: &str) -> Result<f64, FolderError> {
    let path = dir.join("scenario.toml");
    match table.get(key) {
        Some(toml::Value::Float(f)) => Ok(*f),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(v) => Err(malformed(&path, 1, format!("`{key}` = {v} is not a number"))),
        None => Err(malformed(&path, 1, format!("no key `{key}`"))),
    }
}

pub fn read_lambdas(dir: &Path) -> Result<Lambdas, FolderError> {
    let t = read_scenario_table(dir)?;
    Ok(Lambdas {
        ta: scenario_number(dir, &t, "lambda_ta")?,
        th: scenario_number(dir, &t, "lambda_th")?,
        tr: scenario_number(dir, &t, "lambda_tr")?,
    })
}

/// `agents.json` of a multi-process run.
pub fn read_agents(dir: &Path) -> Result<schema::Agents, FolderError> {
    let path = dir.join("agents.json");
    serde_json::from_str(&read(&path)?).map_err(|e| json_error(&path, e))
}

pub fn read_summary(dir: &Path) -> Result<Summary, FolderError> {
    let path = dir.join("summary.json");
    serde_json::from_str(&read(&path)?).map_err(|e| json_error(&path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir_with(files: &[(&str, &str)]) -> PathBuf {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let d = std::env::temp_dir().join(format!(
            "swarm-folder-{}-{}",
            std::process::id(),
            N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("fields")).unwrap();
        for (name, text) in files {
            std::fs::write(d.join(name), text).unwrap();
        }
        d
    }

    fn world(width: i32, height: i32, uavs: u32) -> World {
        let uavs: Vec<Start> = (0..uavs).map(|id| Start { heading: "N".into(), id, x: 0, y: 0 }).collect();
        let text = serde_json::json!({"width": width, "height": height, "obstacles": [], "targets": [], "uavs": uavs});
        serde_json::from_value(text).unwrap()
    }

    #[test]
    fn trajectories_parse_cells_and_continuous_positions() {
        let d = dir_with(&[(
            "trajectories.csv",
            "step,uav,x,y,heading,mode\n0,0,1,1,N,start\n0,1,3,1,N,start\n1,0,1,2,N,info\n1,1,12.5,0.25,E,leader\n",
        )]);
        let t = read_trajectories(&d, &world(20, 20, 2)).unwrap();
        assert_eq!(t.paths.len(), 2);
        assert_eq!(t.upto(0, 5), vec![(1.0, 1.0), (1.0, 2.0)]);
        assert_eq!(t.upto(1, 0), vec![(3.0, 1.0)]);
        assert_eq!(t.paths[1][1].x, 12.5);
        assert!(t.ever(1, "leader") && !t.ever(0, "leader"));
        assert_eq!(t.last_step(), 1);
    }

    #[test]
    fn a_bad_line_is_named() {
        let d = dir_with(&[("trajectories.csv", "step,uav,x,y,heading,mode\n0,0,1,1,N,start\n1,0,abc,2,N,info\n")]);
        let e = read_trajectories(&d, &world(20, 20, 1)).unwrap_err().to_string();
        assert!(e.contains("trajectories.csv:3") && e.contains("abc"), "{e}");
        let d = dir_with(&[("metrics.csv", "step,coverage\n1,0.5\n")]);
        let e = read_metrics(&d).unwrap_err().to_string();
        assert!(e.contains("metrics.csv:1") && e.contains("targets_found"), "{e}");
        let d = dir_with(&[("metrics.csv", "step,targets_found,coverage\n1,0,0.5\n1,0,0.6\n")]);
        assert!(read_metrics(&d).unwrap_err().to_string().contains("metrics.csv:3"));
        let d = dir_with(&[("events.jsonl", "{\"step\":1,\"event\":\"target_found\",\"target\":0,\"uav\":1}\n{oops\n")]);
        assert!(read_events(&d).unwrap_err().to_string().contains("events.jsonl:2"));
        let d = dir_with(&[("world.json", "{\n\"width\": 5,\n\"height\": \"x\"}")]);
        assert!(read_world(&d).unwrap_err().to_string().contains("world.json:3"));
    }

    /// Values no run can write (issue 11, item 9): named with the file and the line.
    #[test]
    fn impossible_trajectories_are_rejected() {
        let head = "step,uav,x,y,heading,mode\n0,0,1,1,N,start\n";
        for (row, want) in [("1,99,1,1,N,info", "uav 99"), ("1,0,100000,-7,N,info", "(100000, -7)"), ("1,0,1,2,ZZ,info", "`ZZ`")] {
            let text = format!("{head}{row}\n");
            let d = dir_with(&[("trajectories.csv", text.as_str())]);
            let e = read_trajectories(&d, &world(50, 50, 8)).unwrap_err().to_string();
            assert!(e.contains("trajectories.csv:3") && e.contains(want), "{row}: {e}");
        }
    }

    #[test]
    fn completeness_is_the_marker() {
        let d = dir_with(&[("summary.json", "{}")]);
        let e = check_complete(&d).unwrap_err();
        assert!(matches!(e, FolderError::Incomplete { .. }) && e.to_string().contains("incomplete"), "{e}");
        crate::schema::mark_complete(&d).unwrap();
        assert!(is_complete(&d));
        std::fs::write(d.join(schema::COMPLETE), "{\"complete\": false, \"format\": 1}").unwrap();
        assert!(!is_complete(&d));
    }

    #[test]
    fn a_missing_file_says_which() {
        let d = dir_with(&[]);
        let e = read_world(&d).unwrap_err();
        assert!(matches!(e, FolderError::Missing { .. }));
        assert!(e.to_string().contains("world.json"), "{e}");
    }

    #[test]
    fn events_keep_model_events_and_skip_faults() {
        let d = dir_with(&[(
            "events.jsonl",
            "{\"step\":3,\"event\":\"target_found\",\"target\":1,\"uav\":0}\n\
             {\"agent\":\"uav 2\",\"event\":\"agent_died\",\"pid\":7,\"status\":\"gone\",\"step\":4}\n\
             {\"step\":9,\"event\":\"revisit_signal\",\"target\":1}\n\
             {\"step\":12,\"event\":\"target_revisited\",\"target\":1,\"uav\":3,\"response\":3}\n\
             {\"step\":20,\"event\":\"leader_arrived\",\"uav\":0}\n",
        )]);
        let e = read_events(&d).unwrap();
        assert_eq!(e.found, vec![(3, 1)]);
        assert_eq!(e.signals, vec![(9, 1)]);
        assert_eq!(e.revisits, vec![(12, 1, 3)]);
        assert_eq!(e.leader_arrived, Some((20, 0)));
    }

    #[test]
    fn the_event_log_keeps_every_model_event_and_faults_apart() {
        let d = dir_with(&[(
            "events.jsonl",
            "{\"step\":1,\"event\":\"obstacle_marked\",\"x\":4,\"y\":0,\"uav\":2}\n\
             {\"step\":3,\"event\":\"target_found\",\"target\":1,\"uav\":0}\n\
             {\"agent\":\"uav 2\",\"event\":\"agent_died\",\"pid\":7,\"status\":\"gone\",\"step\":4}\n\
             {\"step\":12,\"event\":\"target_revisited\",\"target\":1,\"uav\":3,\"response\":3}\n",
        )]);
        let e = read_event_log(&d).unwrap();
        assert_eq!(
            e.model,
            vec![
                LoggedEvent::ObstacleMarked { step: 1, x: 4, y: 0, uav: 2 },
                LoggedEvent::Found { step: 3, target: 1, uav: 0 },
                LoggedEvent::Revisited { step: 12, target: 1, uav: 3, response: 3 }
            ]
        );
        assert_eq!(e.faults, vec![FaultEvent { step: 4, event: "agent_died".into(), agent: "uav 2".into(), recovery_ms: None }]);
        let d = dir_with(&[("events.jsonl", "{\"step\":1,\"event\":\"obstacle_marked\",\"x\":4}\n")]);
        let err = read_event_log(&d).unwrap_err().to_string();
        assert!(err.contains("events.jsonl:1") && err.contains("`y`"), "{err}");
        let d = dir_with(&[("trajectories.csv", "step,uav,x,y,heading,mode\n0,0,1,1,N,start\n0,1,1,1,SE,start\n1,0,1,1,Q,info\n")]);
        let err = read_headings(&d).unwrap_err().to_string();
        assert!(err.contains("trajectories.csv:4") && err.contains("`Q`"), "{err}");
    }

    #[test]
    fn fields_need_every_cell_once() {
        let full = "x,y,target,obstacle,path\n0,0,1,0,2\n1,0,0,1,2\n0,1,0,0,2\n1,1,0.5,0,1.5\n";
        let d = dir_with(&[("fields/step_000007.csv", full), ("fields/step_000100.csv", full), ("fields/notes.txt", "")]);
        assert_eq!(field_steps(&d).unwrap(), vec![7, 100]);
        let f = read_fields(&d, 7, 2, 2).unwrap();
        assert_eq!(f.target, vec![1.0, 0.0, 0.0, 0.5]);
        let w = f.weighted(Lambdas { ta: 1.0, th: -0.3, tr: 0.3 });
        assert!((w[1] - (-0.3 + 0.6)).abs() < 1e-15);
        assert_eq!(w[3], 0.5 + 0.3 * 1.5);
        let d = dir_with(&[("fields/step_000001.csv", "x,y,target,obstacle,path\n0,0,1,0,2\n")]);
        assert!(read_fields(&d, 1, 2, 2).unwrap_err().to_string().contains("missing"));
        let d = dir_with(&[("fields/step_000001.csv", "x,y,target,obstacle,path\n0,0,1,0,2\n0,0,1,0,2\n")]);
        assert!(read_fields(&d, 1, 2, 2).unwrap_err().to_string().contains("step_000001.csv:3"));
    }

    #[test]
    fn lambdas_from_the_scenario() {
        let d = dir_with(&[("scenario.toml", "lambda_ta = 1.0\nlambda_th = -0.3\nlambda_tr = 0\n")]);
        assert_eq!(read_lambdas(&d).unwrap(), Lambdas { ta: 1.0, th: -0.3, tr: 0.0 });
        let d = dir_with(&[("scenario.toml", "lambda_ta = 1.0\nlambda_th = \"x\"\n")]);
        assert!(read_lambdas(&d).unwrap_err().to_string().contains("lambda_th"));
        let d = dir_with(&[("scenario.toml", "a = 1\nb = = 2\n")]);
        assert!(read_lambdas(&d).unwrap_err().to_string().contains("scenario.toml:2"), "{}", read_lambdas(&d).unwrap_err());
    }
}
