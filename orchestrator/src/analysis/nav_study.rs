//! The navigation study's results (`orchestrator nav-study`): one CSV row per map kind, seed
//! and leader mode, read back, summarised per map kind, tabled, drawn and put in words for
//! `REPORT.md`.
//!
//! `study.csv`: `kind,seed,angle_deg,model,leader,arrival,path,straight,followers_in`
//! (`model` = the reading of Section 5, see `experiments::nav_study::MODELS`; `arrival`
//! empty = trapped: no arrival within the step limit; `path` = the leader's path length in
//! cells until it arrived, or until the limit; `straight` = start to region centre;
//! `followers_in` = the share of followers in the region 50 steps after the arrival, empty
//! without an arrival). A file with the older header `kind,seed,angle_deg,leader,arrival,
//! path,straight` reads as model `printed` without `followers_in`.

use crate::analysis::folder::FolderError;
use crate::analysis::plot::{colour, size, Align, Axis, Canvas, Chart, Legend, Rect, Series};
use std::fmt::Write;
use std::path::Path;

/// The header of `study.csv`.
pub const HEADER: &str = "kind,seed,angle_deg,model,leader,arrival,path,straight,followers_in";
/// The header before the study had models.
const HEADER_V1: &str = "kind,seed,angle_deg,leader,arrival,path,straight";

/// The leader modes, in the order of every table.
pub const MODES: [&str; 2] = ["vector", "scalar"];

/// The readings of Section 5, in the order of every table (`experiments::nav_study::MODELS`).
pub const MODELS: [&str; 5] = ["printed", "field", "sight", "follow", "grounded"];

/// How many steps after the leader's arrival the flock is looked at (`followers_in`).
pub const FOLLOW_UP: u32 = 50;

/// The followers' target: this share in the region 50 steps after the leader's arrival.
pub const FLOCK_TARGET: f64 = 0.8;

/// One flight of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    pub kind: String,
    pub seed: u64,
    /// The angle from the leader's start to the region's centre, degrees from east.
    pub angle: f64,
    /// The reading of Section 5 (`printed`, `field`, `sight`, `follow`, `grounded`).
    pub model: String,
    pub leader: String,
    pub arrival: Option<u32>,
    pub path: f64,
    pub straight: f64,
    /// The share of followers in the region 50 steps after the leader's arrival.
    pub followers_in: Option<f64>,
}

impl StudyRow {
    /// The CSV line (no newline); floats print so that they read back exactly.
    pub fn csv(&self) -> String {
        let a = self.arrival.map_or(String::new(), |a| a.to_string());
        let f = self.followers_in.map_or(String::new(), |f| f.to_string());
        format!("{},{},{},{},{},{a},{},{},{f}", self.kind, self.seed, self.angle, self.model, self.leader, self.path, self.straight)
    }
}

/// Read `study.csv`; a malformed line is an error naming the file and the line.
pub fn read_study(path: &Path) -> Result<Vec<StudyRow>, FolderError> {
    let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => FolderError::Missing { path: path.to_path_buf() },
        _ => FolderError::Io { path: path.to_path_buf(), source: e },
    })?;
    let bad = |line: usize, reason: String| FolderError::Malformed { path: path.to_path_buf(), line, reason };
    let mut lines = text.lines();
    let v1 = match lines.next() {
        Some(HEADER) => false,
        Some(HEADER_V1) => true,
        _ => return Err(bad(1, format!("the header is not `{HEADER}`"))),
    };
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        let n = i + 2;
        let mut f: Vec<&str> = l.split(',').collect();
        if v1 && f.len() == 7 {
            f.insert(3, "printed");
            f.push("");
        }
        if f.len() != 9 {
            return Err(bad(n, format!("{} fields, not 9: `{l}`", f.len())));
        }
        let num = |k: usize, what: &str| {
            f[k].parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| bad(n, format!("{what} `{}` is not a number", f[k])))
        };
        if !MODELS.contains(&f[3]) {
            return Err(bad(n, format!("model `{}` is not one of {}", f[3], MODELS.join(", "))));
        }
        if !MODES.contains(&f[4]) {
            return Err(bad(n, format!("leader `{}` is neither vector nor scalar", f[4])));
        }
        let arrival = match f[5] {
            "" => None,
            a => Some(a.parse::<u32>().map_err(|_| bad(n, format!("arrival `{a}` is not a step")))?),
        };
        let followers_in = match f[8] {
            "" => None,
            _ => Some(num(8, "followers_in")?)
                .filter(|v| (0.0..=1.0).contains(v))
                .map(Some)
                .ok_or_else(|| bad(n, format!("followers_in `{}` is not a share in 0..1", f[8])))?,
        };
        rows.push(StudyRow {
            kind: f[0].to_string(),
            seed: f[1].parse().map_err(|_| bad(n, format!("seed `{}` is not a whole number", f[1])))?,
            angle: num(2, "angle_deg")?,
            model: f[3].to_string(),
            leader: f[4].to_string(),
            arrival,
            path: num(6, "path")?,
            straight: num(7, "straight")?,
            followers_in,
        });
    }
    Ok(rows)
}

/// One map kind and leader mode over its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSummary {
    pub runs: usize,
    pub arrived: usize,
    /// Median arrival step over the runs that arrived.
    pub median_arrival: Option<f64>,
    /// Median of path length / straight line over the runs that arrived.
    pub median_ratio: Option<f64>,
    /// Median share of followers in the region 50 steps after the arrival, over the runs
    /// that arrived and measured it.
    pub median_followers: Option<f64>,
    /// Runs whose share reached [`FLOCK_TARGET`].
    pub flock_ok: usize,
}

/// One map kind under one model: its two modes and the seeds where both arrived, compared.
#[derive(Debug, Clone, PartialEq)]
pub struct KindSummary {
    pub kind: String,
    pub model: String,
    pub modes: [ModeSummary; 2],
    /// Seeds both arrived on, and the median of (scalar - vector) arrival steps over them.
    pub both: usize,
    pub median_gain: Option<f64>,
    /// Seeds where the vector leader arrived first, the scalar first, ties (trapped counts as last).
    pub vector_first: usize,
    pub scalar_first: usize,
    /// The seeds of `vector_first` and `scalar_first`.
    pub vector_seeds: Vec<u64>,
    pub scalar_seeds: Vec<u64>,
}

fn median(v: Vec<f64>) -> Option<f64> {
    crate::stats::median(&v)
}

/// Per model and map kind: the models in [`MODELS`] order, the kinds in the order they
/// first appear.
pub fn summarise(rows: &[StudyRow]) -> Vec<KindSummary> {
    let mut kinds: Vec<&str> = Vec::new();
    for r in rows {
        if !kinds.contains(&r.kind.as_str()) {
            kinds.push(&r.kind);
        }
    }
    let models: Vec<&str> = MODELS.iter().copied().filter(|m| rows.iter().any(|r| r.model == *m)).collect();
    let groups: Vec<(&str, &str)> = models.iter().flat_map(|&m| kinds.iter().map(move |&k| (m, k))).collect();
    groups
        .into_iter()
        .filter(|&(model, k)| rows.iter().any(|r| r.kind == k && r.model == model))
        .map(|(model, k)| {
            let of = |m: &str| rows.iter().filter(|r| r.kind == k && r.model == model && r.leader == m).collect::<Vec<_>>();
            let mode = |m: &str| {
                let rs = of(m);
                let arr: Vec<&&StudyRow> = rs.iter().filter(|r| r.arrival.is_some()).collect();
                ModeSummary {
                    runs: rs.len(),
                    arrived: arr.len(),
                    median_arrival: median(arr.iter().map(|r| r.arrival.unwrap_or(0) as f64).collect()),
                    median_ratio: median(arr.iter().filter(|r| r.straight > 0.0).map(|r| r.path / r.straight).collect()),
                    median_followers: median(arr.iter().filter_map(|r| r.followers_in).collect()),
                    flock_ok: arr.iter().filter(|r| r.followers_in.is_some_and(|f| f >= FLOCK_TARGET)).count(),
                }
            };
            let (v, s) = (of("vector"), of("scalar"));
            let mut gains = Vec::new();
            let (mut vf, mut sf) = (0, 0);
            let (mut vs, mut ss) = (Vec::new(), Vec::new());
            for a in &v {
                let Some(b) = s.iter().find(|b| b.seed == a.seed) else { continue };
                if let (Some(x), Some(y)) = (a.arrival, b.arrival) {
                    gains.push(y as f64 - x as f64);
                }
                let key = |r: Option<u32>| r.unwrap_or(u32::MAX);
                match key(a.arrival).cmp(&key(b.arrival)) {
                    std::cmp::Ordering::Less => {
                        vf += 1;
                        vs.push(a.seed);
                    }
                    std::cmp::Ordering::Greater => {
                        sf += 1;
                        ss.push(a.seed);
                    }
                    std::cmp::Ordering::Equal => {}
                }
            }
            KindSummary {
                kind: k.to_string(),
                model: model.to_string(),
                modes: [mode("vector"), mode("scalar")],
                both: gains.len(),
                median_gain: median(gains),
                vector_first: vf,
                scalar_first: sf,
                vector_seeds: vs,
                scalar_seeds: ss,
            }
        })
        .collect()
}

fn num(v: Option<f64>, decimals: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.decimals$}"))
}

/// The markdown table of the summaries: per model and map kind, for each leader mode the
/// arrivals, the median arrival step, path over line and share of followers in the region 50
/// steps after the arrival (with the runs that reached [`FLOCK_TARGET`]); then the two modes
/// compared.
pub fn table(sums: &[KindSummary]) -> String {
    let mut s = String::from(
        "| model | map kind | seeds | vector: arrived | arrival (median) | path / line | followers in | scalar: arrived | arrival (median) | path / line | followers in | scalar - vector, both arrived (median) | vector first / scalar first |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for k in sums {
        let [v, sc] = &k.modes;
        let arrived = |m: &ModeSummary| format!("{} of {}", m.arrived, m.runs);
        let flock = |m: &ModeSummary| match m.median_followers {
            Some(f) => format!("{:.0} % ({} at 80 %)", 100.0 * f, m.flock_ok),
            None => "-".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} ({} seeds) | {} / {} |",
            k.model,
            k.kind,
            v.runs,
            arrived(v),
            num(v.median_arrival, 1),
            num(v.median_ratio, 2),
            flock(v),
            arrived(sc),
            num(sc.median_arrival, 1),
            num(sc.median_ratio, 2),
            flock(sc),
            num(k.median_gain, 1),
            k.both,
            k.vector_first,
            k.scalar_first
        );
    }
    s
}

/// Seeds as a short list (`1, 4, 9`; `none`).
pub fn seed_list(seeds: &[u64]) -> String {
    if seeds.is_empty() {
        "none".into()
    } else {
        seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
    }
}

/// The summaries of one model.
pub fn of_model(sums: &[KindSummary], model: &str) -> Vec<KindSummary> {
    sums.iter().filter(|k| k.model == model).cloned().collect()
}

/// The summaries of `model` on `kinds`, and both leaders' arrivals and runs over them.
pub fn on_kinds(sums: &[KindSummary], model: &str, kinds: &[&str]) -> (Vec<KindSummary>, usize, usize) {
    let ks: Vec<KindSummary> = of_model(sums, model).into_iter().filter(|k| kinds.contains(&k.kind.as_str())).collect();
    let (a, n) = ks.iter().flat_map(|k| k.modes.iter()).fold((0, 0), |(a, n), m| (a + m.arrived, n + m.runs));
    (ks, a, n)
}

/// Which ingredient matters: for each model, the arrivals of both leaders on the kinds that
/// trap the printed reading (where it arrives on at most half the runs), against printed.
pub fn ingredients(sums: &[KindSummary]) -> String {
    let printed = of_model(sums, "printed");
    let traps: Vec<&str> = printed.iter().filter(|k| k.modes.iter().all(|m| 2 * m.arrived <= m.runs)).map(|k| k.kind.as_str()).collect();
    if traps.is_empty() {
        return "No map kind traps the printed reading on at least half its runs, so no ingredient has anything to mend.".into();
    }
    let mut s = format!("On the kinds that trap the printed reading ({}), both leaders' arrivals: ", traps.join(", "));
    let parts: Vec<String> = MODELS
        .iter()
        .filter_map(|m| {
            let (ks, a, n) = on_kinds(sums, m, &traps);
            if ks.is_empty() {
                return None;
            }
            let f: Vec<f64> = ks.iter().filter_map(|k| k.modes[0].median_followers).collect();
            let flock = median(f).map_or(String::new(), |f| format!(", vector followers in {:.0} %", 100.0 * f));
            Some(format!("{m} {a} of {n}{flock}"))
        })
        .collect();
    s += &parts.join("; ");
    s += ".";
    s
}

/// The plain sentences: where vector pheromones help, by how much, and where the paper's gap
/// (102 - 67 = 35 steps) shows.
pub fn verdict(sums: &[KindSummary], paper: (u32, u32)) -> String {
    let gap = paper.1 as f64 - paper.0 as f64;
    let mut s = String::new();
    let helps: Vec<String> = sums
        .iter()
        .filter(|k| k.median_gain.is_some_and(|g| g >= 1.0) || k.modes[1].arrived + 1 < k.modes[0].arrived)
        .map(|k| {
            let [v, sc] = &k.modes;
            format!(
                "{} (scalar - vector {} steps where both arrive; trapped {} vs {} of {})",
                k.kind,
                num(k.median_gain, 1),
                sc.runs - sc.arrived,
                v.runs - v.arrived,
                v.runs
            )
        })
        .collect();
    let hurts: Vec<&str> = sums
        .iter()
        .filter(|k| k.median_gain.is_some_and(|g| g <= -1.0) || k.modes[0].arrived + 1 < k.modes[1].arrived)
        .map(|k| k.kind.as_str())
        .collect();
    if helps.is_empty() {
        let _ = write!(s, "Vector pheromones help on none of the map kinds: the median arrival steps differ by less than a step and neither mode is trapped markedly less often. ");
    } else {
        let _ = write!(s, "Vector pheromones help on: {}. ", helps.join("; "));
    }
    if !hurts.is_empty() {
        let _ = write!(s, "Scalar pheromones do better on: {}. ", hurts.join(", "));
    }
    let both_trapped: Vec<String> = sums
        .iter()
        .filter(|k| k.modes.iter().all(|m| m.runs > 0 && 2 * (m.runs - m.arrived) >= m.runs))
        .map(|k| {
            format!(
                "{} ({} and {} of {})",
                k.kind,
                k.modes[0].runs - k.modes[0].arrived,
                k.modes[1].runs - k.modes[1].arrived,
                k.modes[0].runs
            )
        })
        .collect();
    if !both_trapped.is_empty() {
        let _ =
            write!(s, "Both leaders are trapped on at least half the seeds of: {} (vector and scalar trapped). ", both_trapped.join(", "));
    }
    let paper_like: Vec<&str> = sums.iter().filter(|k| k.median_gain.is_some_and(|g| g >= 0.5 * gap)).map(|k| k.kind.as_str()).collect();
    if paper_like.is_empty() {
        let best = sums.iter().filter_map(|k| k.median_gain.map(|g| (g, k.kind.as_str()))).max_by(|a, b| a.0.total_cmp(&b.0));
        let _ = write!(
            s,
            "The paper's gap ({} against {} steps, {gap:.0} steps) appears on none of them: the largest median gain where both arrive is {} steps ({}). ",
            paper.0,
            paper.1,
            best.map_or("-".into(), |b| format!("{:.1}", b.0)),
            best.map_or("-", |b| b.1)
        );
    } else {
        let _ = write!(s, "A gap of at least half the paper's ({gap:.0} steps) appears on: {}. ", paper_like.join(", "));
    }
    let wins: Vec<String> = sums
        .iter()
        .filter(|k| k.vector_first + k.scalar_first > 0)
        .map(|k| format!("{}: vector on {}, scalar on {}", k.kind, seed_list(&k.vector_seeds), seed_list(&k.scalar_seeds)))
        .collect();
    if !wins.is_empty() {
        let _ = write!(s, "Seeds where each arrives first (a trapped leader counts as last): {}. ", wins.join("; "));
    }
    s
}

/// Four panels against the map kind: median arrival step (dots: every arrival), the share
/// trapped, the median path length over the straight line, the median share of followers in
/// the region 50 steps after the arrival; vector and scalar side by side, under the printed
/// and the grounded reading (or whichever models the rows hold, if neither).
pub fn figure(rows: &[StudyRow], title: &str) -> Canvas {
    let sums = summarise(rows);
    let mut kinds: Vec<&str> = Vec::new();
    for k in &sums {
        if !kinds.contains(&k.kind.as_str()) {
            kinds.push(&k.kind);
        }
    }
    let present = |m: &str| sums.iter().any(|k| k.model == m);
    let mut models: Vec<&str> = ["printed", "grounded"].into_iter().filter(|m| present(m)).collect();
    if models.is_empty() {
        models = MODELS.iter().copied().filter(|m| present(m)).collect();
    }
    let ticks: Vec<(f64, String)> = kinds.iter().enumerate().map(|(i, k)| (i as f64, k.to_string())).collect();
    let (w, h) = (1640, 860);
    let mut c = Canvas::new(w, h);
    c.text(w as f64 / 2.0, 8.0, title, size::TITLE, colour::TEXT, Align::Centre);
    let xr = (-0.5, kinds.len().max(1) as f64 - 0.5);
    type Get = fn(&ModeSummary) -> Option<f64>;
    let panels: [(&str, &str, Get); 4] = [
        ("arrival step (median; dots: every arrival)", "step", |m| m.median_arrival),
        ("trapped (no arrival within the limit)", "share of seeds", |m| (m.runs > 0).then(|| (m.runs - m.arrived) as f64 / m.runs as f64)),
        ("path length / straight line (median)", "ratio", |m| m.median_ratio),
        ("followers in the region 50 steps after the arrival (median)", "share", |m| m.median_followers),
    ];
    let series = models.len() * MODES.len();
    for (pi, (name, unit, get)) in panels.iter().enumerate() {
        let mut ch = Chart::new(*name, Axis::new("map kind").range(xr.0, xr.1), Axis::new(*unit));
        ch.x.ticks = Some(ticks.clone());
        ch.legend = Legend::TopLeft;
        if pi == 1 || pi == 3 {
            ch.y.range = Some((0.0, 1.0));
        }
        for (oi, model) in models.iter().enumerate() {
            for (mi, m) in MODES.iter().enumerate() {
                let si = oi * MODES.len() + mi;
                let col = colour::series(oi * 3 + mi);
                let dx = 0.5 * ((si as f64 + 0.5) / series as f64 - 0.5);
                let of = |k: &str| sums.iter().find(|s| s.kind == k && s.model == *model).map(|s| &s.modes[mi]);
                let pts: Vec<(f64, f64)> = kinds.iter().enumerate().filter_map(|(i, k)| get(of(k)?).map(|v| (i as f64 + dx, v))).collect();
                if pi == 0 {
                    let dots: Vec<(f64, f64)> = rows
                        .iter()
                        .filter(|r| r.leader == *m && r.model == *model)
                        .filter_map(|r| Some((kinds.iter().position(|k| *k == r.kind)? as f64 + dx, r.arrival? as f64)))
                        .collect();
                    ch.add(Series::points("", colour::lighten(col, 0.45), dots, 2.0));
                }
                ch.add(Series::points(format!("{model}, {m}"), col, pts, 5.0));
            }
        }
        c.chart(Rect::new((pi as i32 % 2) * 820, 30 + (pi as i32 / 2) * 415, 820, 410), &ch);
    }
    c
}

/// One map flown under two readings, for the study's example figure: written by
/// `orchestrator nav-study` as `example.json`, drawn by [`example_figure`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Example {
    pub kind: String,
    pub seed: u64,
    pub width: i32,
    pub height: i32,
    /// Obstacle cells `[x, y]`.
    pub obstacles: Vec<[i32; 2]>,
    /// The target region `[x, y, w, h]` and its centre.
    pub region: [i32; 4],
    pub centre: [i32; 2],
    pub flights: Vec<ExampleFlight>,
}

/// One reading's flight of the vector leader on the example map.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExampleFlight {
    pub model: String,
    pub arrival: Option<u32>,
    /// The guiding field at the start (after the warm-up), row-major, `y` outer.
    pub field: Vec<f64>,
    /// The leader's positions from its start until the arrival (or the limit).
    pub leader: Vec<[f64; 2]>,
    /// Each follower's positions over the same steps.
    pub followers: Vec<Vec<[f64; 2]>>,
}

/// Read `example.json`; a malformed file is an error naming it.
pub fn read_example(path: &Path) -> Result<Example, FolderError> {
    let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => FolderError::Missing { path: path.to_path_buf() },
        _ => FolderError::Io { path: path.to_path_buf(), source: e },
    })?;
    let e: Example = serde_json::from_str(&text).map_err(|err| FolderError::Malformed {
        path: path.to_path_buf(),
        line: err.line(),
        reason: err.to_string(),
    })?;
    let cells = (e.width.max(0) as usize) * (e.height.max(0) as usize);
    if let Some(f) = e.flights.iter().find(|f| f.field.len() != cells) {
        return Err(FolderError::Malformed {
            path: path.to_path_buf(),
            line: 1,
            reason: format!("the {} field holds {} values, not {} ({} x {})", f.model, f.field.len(), cells, e.width, e.height),
        });
    }
    Ok(e)
}

/// The example: one panel per flight, the log10 of its guiding field (obstacle cells, which
/// hold nothing among free cells, drawn as obstacles), the leader's path and the followers'.
pub fn example_figure(e: &Example) -> Canvas {
    use crate::analysis::plot::map;
    let mut layer = map::MapLayer {
        width: e.width,
        height: e.height,
        obstacles: vec![false; (e.width * e.height).max(0) as usize],
        ..Default::default()
    };
    for &[x, y] in &e.obstacles {
        if (0..e.width).contains(&x) && (0..e.height).contains(&y) {
            layer.obstacles[(y * e.width + x) as usize] = true;
        }
    }
    let [rx, ry, rw, rh] = e.region;
    layer.region =
        Some(map::Region { x: rx as f64, y: ry as f64, w: rw as f64, h: rh as f64, centre: (e.centre[0] as f64, e.centre[1] as f64) });
    let cell = map::cell_for(e.width, e.height, 560);
    let (pw, ph) = map::panel_size(e.width, e.height, cell, true, map::BAR);
    let n = e.flights.len().max(1) as i32;
    let mut c = Canvas::new((pw * n) as u32, (ph + 34) as u32);
    c.text(
        (pw * n) as f64 / 2.0,
        8.0,
        &format!("{} seed {}: the guiding field (log10) and the paths, vector leader", e.kind, e.seed),
        size::TITLE,
        colour::TEXT,
        Align::Centre,
    );
    for (i, f) in e.flights.iter().enumerate() {
        let logv: Vec<f64> =
            f.field.iter().zip(&layer.obstacles).map(|(&v, &o)| if o || v <= 0.0 { f64::NAN } else { v.log10() }).collect();
        let arrival = f.arrival.map_or("did not arrive".to_string(), |a| format!("arrived at step {a}"));
        let title = format!("{}: {arrival}", f.model);
        let frame = map::heatmap(&mut c, Rect::new(i as i32 * pw, 34, pw, ph), &title, &layer, &logv);
        for p in &f.followers {
            let pts: Vec<(f64, f64)> = p.iter().map(|q| (q[0], q[1])).collect();
            map::path(&mut c, &frame, &pts, colour::lighten(colour::series(1), 0.2), 1.0, 0.7);
        }
        let pts: Vec<(f64, f64)> = f.leader.iter().map(|q| (q[0], q[1])).collect();
        map::path(&mut c, &frame, &pts, colour::series(3), 2.5, 0.95);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(kind: &str, seed: u64, leader: &str, arrival: Option<u32>, path: f64) -> StudyRow {
        StudyRow {
            kind: kind.into(),
            seed,
            angle: 45.0,
            model: "printed".into(),
            leader: leader.into(),
            arrival,
            path,
            straight: 50.0,
            followers_in: arrival.map(|a| if a < 50 { 0.875 } else { 0.5 }),
        }
    }

    #[test]
    fn rows_round_trip_and_bad_lines_name_file_and_line() {
        let rows = vec![row("open", 1, "vector", Some(30), 60.5), row("open", 1, "scalar", None, 999.25)];
        let d = std::env::temp_dir().join(format!("swarm-nav-study-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("study.csv");
        let text: String = std::iter::once(HEADER.to_string()).chain(rows.iter().map(StudyRow::csv)).map(|l| l + "\n").collect();
        std::fs::write(&p, &text).unwrap();
        assert_eq!(read_study(&p).unwrap(), rows);
        std::fs::write(&p, text.replace("scalar,,", "sideways,,")).unwrap();
        let e = read_study(&p).unwrap_err().to_string();
        assert!(e.contains("study.csv:3") && e.contains("sideways"), "{e}");
        std::fs::write(&p, text.replace("60.5", "far")).unwrap();
        let e = read_study(&p).unwrap_err().to_string();
        assert!(e.contains("study.csv:2") && e.contains("far"), "{e}");
        std::fs::write(&p, text.replace("printed,scalar", "magic,scalar")).unwrap();
        let e = read_study(&p).unwrap_err().to_string();
        assert!(e.contains("study.csv:3") && e.contains("magic") && e.contains("grounded"), "{e}");
        std::fs::write(&p, text.replace(",0.875", ",1.5")).unwrap();
        let e = read_study(&p).unwrap_err().to_string();
        assert!(e.contains("study.csv:2") && e.contains("1.5"), "{e}");
        // a file of the study before it had models reads as the printed model
        std::fs::write(&p, "kind,seed,angle_deg,leader,arrival,path,straight\nopen,1,45,vector,30,60.5,50\n").unwrap();
        let old = read_study(&p).unwrap();
        assert_eq!((old[0].model.as_str(), old[0].arrival, old[0].followers_in), ("printed", Some(30), None));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn summaries_count_traps_and_gains_per_kind() {
        let rows = vec![
            row("open", 1, "vector", Some(40), 80.0),
            row("open", 1, "scalar", Some(40), 80.0),
            row("open", 2, "vector", Some(42), 84.0),
            row("open", 2, "scalar", Some(44), 90.0),
            row("u", 1, "vector", Some(60), 120.0),
            row("u", 1, "scalar", None, 300.0),
            row("u", 2, "vector", Some(50), 100.0),
            row("u", 2, "scalar", Some(90), 160.0),
        ];
        let s = summarise(&rows);
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].kind.as_str(), s[0].median_gain, s[0].vector_first, s[0].scalar_first), ("open", Some(1.0), 1, 0));
        assert_eq!(s[1].modes[1].arrived, 1);
        assert_eq!(s[1].modes[0].median_arrival, Some(55.0));
        assert_eq!(s[1].median_gain, Some(40.0));
        assert_eq!(s[1].modes[0].median_ratio, Some(2.2));
        let v = verdict(&s, (67, 102));
        assert!(v.contains("help on: open") && v.contains("u (scalar - vector 40.0"), "{v}");
        assert!(v.contains("at least half the paper's (35 steps) appears on: u."), "{v}");
        assert!(v.contains("open: vector on 2, scalar on none; u: vector on 1, 2, scalar on none"), "{v}");
        let t = table(&s);
        assert!(t.contains("| printed | u | 2 | 2 of 2 | 55.0 | 2.20 | 50 % (0 at 80 %) | 1 of 2 | 90.0 |"), "{t}");
        assert!(t.contains("| printed | open | 2 | 2 of 2 | 41.0 | 1.64 | 88 % (2 at 80 %) |"), "{t}");
        // nothing to gain anywhere: said so
        let flat: Vec<StudyRow> = rows.iter().filter(|r| r.kind == "open" && r.seed == 1).cloned().collect();
        assert!(verdict(&summarise(&flat), (67, 102)).contains("help on none"));
        let stuck = vec![row("pit", 1, "vector", None, 10.0), row("pit", 1, "scalar", None, 10.0)];
        assert!(verdict(&summarise(&stuck), (67, 102)).contains("trapped on at least half the seeds of: pit (1 and 1 of 1)"));
    }

    #[test]
    fn the_example_round_trips_and_draws() {
        let field: Vec<f64> = (0..12).map(|i| i as f64).collect();
        let flight = |m: &str| ExampleFlight {
            model: m.into(),
            arrival: Some(3),
            field: field.clone(),
            leader: vec![[0.0, 0.0], [1.5, 1.0], [2.0, 2.0]],
            followers: vec![vec![[0.0, 1.0], [1.0, 1.0]]],
        };
        let e = Example {
            kind: "u-shape".into(),
            seed: 2,
            width: 4,
            height: 3,
            obstacles: vec![[1, 1]],
            region: [2, 1, 2, 2],
            centre: [3, 2],
            flights: vec![flight("printed"), flight("grounded")],
        };
        let d = std::env::temp_dir().join(format!("swarm-nav-example-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("example.json");
        std::fs::write(&p, serde_json::to_string(&e).unwrap()).unwrap();
        assert_eq!(read_example(&p).unwrap(), e);
        let mut short = e.clone();
        short.flights[1].field.pop();
        std::fs::write(&p, serde_json::to_string(&short).unwrap()).unwrap();
        let err = read_example(&p).unwrap_err().to_string();
        assert!(err.contains("grounded field holds 11 values, not 12"), "{err}");
        let _ = std::fs::remove_dir_all(&d);
        let svg = example_figure(&e).encode_svg().unwrap();
        assert!(svg.contains("grounded: arrived at step 3") && svg.contains("u-shape seed 2"), "the panels are titled");
    }

    #[test]
    fn the_figure_renders() {
        let rows = vec![row("open", 1, "vector", Some(40), 80.0), row("open", 1, "scalar", None, 80.0)];
        let c = figure(&rows, "study");
        assert!(c.encode_svg().unwrap().contains("map kind"));
        assert!(c.encode_png().is_ok());
    }
}
