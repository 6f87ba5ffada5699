//! The navigation study's results (`orchestrator nav-study`): one CSV row per map kind, seed
//! and leader mode, read back, summarised per map kind, tabled, drawn and put in words for
//! `REPORT.md`.
//!
//! `study.csv`: `kind,seed,angle_deg,leader,arrival,path,straight` (`arrival` empty = trapped:
//! no arrival within the step limit; `path` = the leader's path length in cells until it
//! arrived, or until the limit; `straight` = start to region centre).

use crate::analysis::folder::FolderError;
use crate::analysis::plot::{colour, size, Align, Axis, Canvas, Chart, Legend, Rect, Series};
use std::fmt::Write;
use std::path::Path;

/// The header of `study.csv`.
pub const HEADER: &str = "kind,seed,angle_deg,leader,arrival,path,straight";

/// The leader modes, in the order of every table.
pub const MODES: [&str; 2] = ["vector", "scalar"];

/// One flight of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    pub kind: String,
    pub seed: u64,
    /// The angle from the leader's start to the region's centre, degrees from east.
    pub angle: f64,
    pub leader: String,
    pub arrival: Option<u32>,
    pub path: f64,
    pub straight: f64,
}

impl StudyRow {
    /// The CSV line (no newline); floats print so that they read back exactly.
    pub fn csv(&self) -> String {
        let a = self.arrival.map_or(String::new(), |a| a.to_string());
        format!("{},{},{},{},{a},{},{}", self.kind, self.seed, self.angle, self.leader, self.path, self.straight)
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
    if lines.next() != Some(HEADER) {
        return Err(bad(1, format!("the header is not `{HEADER}`")));
    }
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        let n = i + 2;
        let f: Vec<&str> = l.split(',').collect();
        if f.len() != 7 {
            return Err(bad(n, format!("{} fields, not 7: `{l}`", f.len())));
        }
        let num = |k: usize, what: &str| {
            f[k].parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| bad(n, format!("{what} `{}` is not a number", f[k])))
        };
        if !MODES.contains(&f[3]) {
            return Err(bad(n, format!("leader `{}` is neither vector nor scalar", f[3])));
        }
        let arrival = match f[4] {
            "" => None,
            a => Some(a.parse::<u32>().map_err(|_| bad(n, format!("arrival `{a}` is not a step")))?),
        };
        rows.push(StudyRow {
            kind: f[0].to_string(),
            seed: f[1].parse().map_err(|_| bad(n, format!("seed `{}` is not a whole number", f[1])))?,
            angle: num(2, "angle_deg")?,
            leader: f[3].to_string(),
            arrival,
            path: num(5, "path")?,
            straight: num(6, "straight")?,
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
}

/// One map kind: its two modes and the seeds where both arrived, compared.
#[derive(Debug, Clone, PartialEq)]
pub struct KindSummary {
    pub kind: String,
    pub modes: [ModeSummary; 2],
    /// Seeds both arrived on, and the median of (scalar - vector) arrival steps over them.
    pub both: usize,
    pub median_gain: Option<f64>,
    /// Seeds where the vector leader arrived first, the scalar first, ties (trapped counts as last).
    pub vector_first: usize,
    pub scalar_first: usize,
}

fn median(v: Vec<f64>) -> Option<f64> {
    crate::stats::median(&v)
}

/// Per map kind, in the order the kinds first appear.
pub fn summarise(rows: &[StudyRow]) -> Vec<KindSummary> {
    let mut kinds: Vec<&str> = Vec::new();
    for r in rows {
        if !kinds.contains(&r.kind.as_str()) {
            kinds.push(&r.kind);
        }
    }
    kinds
        .into_iter()
        .map(|k| {
            let of = |m: &str| rows.iter().filter(|r| r.kind == k && r.leader == m).collect::<Vec<_>>();
            let mode = |m: &str| {
                let rs = of(m);
                let arr: Vec<&&StudyRow> = rs.iter().filter(|r| r.arrival.is_some()).collect();
                ModeSummary {
                    runs: rs.len(),
                    arrived: arr.len(),
                    median_arrival: median(arr.iter().map(|r| r.arrival.unwrap_or(0) as f64).collect()),
                    median_ratio: median(arr.iter().filter(|r| r.straight > 0.0).map(|r| r.path / r.straight).collect()),
                }
            };
            let (v, s) = (of("vector"), of("scalar"));
            let mut gains = Vec::new();
            let (mut vf, mut sf) = (0, 0);
            for a in &v {
                let Some(b) = s.iter().find(|b| b.seed == a.seed) else { continue };
                if let (Some(x), Some(y)) = (a.arrival, b.arrival) {
                    gains.push(y as f64 - x as f64);
                }
                let key = |r: Option<u32>| r.unwrap_or(u32::MAX);
                match key(a.arrival).cmp(&key(b.arrival)) {
                    std::cmp::Ordering::Less => vf += 1,
                    std::cmp::Ordering::Greater => sf += 1,
                    std::cmp::Ordering::Equal => {}
                }
            }
            KindSummary {
                kind: k.to_string(),
                modes: [mode("vector"), mode("scalar")],
                both: gains.len(),
                median_gain: median(gains),
                vector_first: vf,
                scalar_first: sf,
            }
        })
        .collect()
}

fn num(v: Option<f64>, decimals: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.decimals$}"))
}

/// The markdown table of the summaries.
pub fn table(sums: &[KindSummary]) -> String {
    let mut s = String::from(
        "| map kind | seeds | vector: arrival (median) | trapped | path / line | scalar: arrival (median) | trapped | path / line | scalar - vector, both arrived (median) | vector first / scalar first |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for k in sums {
        let [v, sc] = &k.modes;
        let trapped = |m: &ModeSummary| format!("{} of {}", m.runs - m.arrived, m.runs);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} ({} seeds) | {} / {} |",
            k.kind,
            v.runs,
            num(v.median_arrival, 1),
            trapped(v),
            num(v.median_ratio, 2),
            num(sc.median_arrival, 1),
            trapped(sc),
            num(sc.median_ratio, 2),
            num(k.median_gain, 1),
            k.both,
            k.vector_first,
            k.scalar_first
        );
    }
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
    s
}

/// Three panels against the map kind: median arrival step (dots: every arrival), the share
/// trapped, the median path length over the straight line; vector and scalar side by side.
pub fn figure(rows: &[StudyRow], title: &str) -> Canvas {
    let sums = summarise(rows);
    let kinds: Vec<&str> = sums.iter().map(|k| k.kind.as_str()).collect();
    let ticks: Vec<(f64, String)> = kinds.iter().enumerate().map(|(i, k)| (i as f64, k.to_string())).collect();
    let (w, h) = (1620, 430);
    let mut c = Canvas::new(w, h);
    c.text(w as f64 / 2.0, 8.0, title, size::TITLE, colour::TEXT, Align::Centre);
    let xr = (-0.5, kinds.len().max(1) as f64 - 0.5);
    type Get = fn(&ModeSummary) -> Option<f64>;
    let panels: [(&str, &str, Get); 3] = [
        ("arrival step (median; dots: every arrival)", "step", |m| m.median_arrival),
        ("trapped (no arrival within the limit)", "share of seeds", |m| (m.runs > 0).then(|| (m.runs - m.arrived) as f64 / m.runs as f64)),
        ("path length / straight line (median)", "ratio", |m| m.median_ratio),
    ];
    for (pi, (name, unit, get)) in panels.iter().enumerate() {
        let mut ch = Chart::new(*name, Axis::new("map kind").range(xr.0, xr.1), Axis::new(*unit));
        ch.x.ticks = Some(ticks.clone());
        ch.legend = Legend::TopLeft;
        if pi == 1 {
            ch.y.range = Some((0.0, 1.0));
        }
        for (mi, m) in MODES.iter().enumerate() {
            let col = colour::series(mi * 3);
            let dx = if mi == 0 { -0.12 } else { 0.12 };
            let pts: Vec<(f64, f64)> = sums.iter().enumerate().filter_map(|(i, k)| get(&k.modes[mi]).map(|v| (i as f64 + dx, v))).collect();
            if pi == 0 {
                let dots: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| r.leader == *m)
                    .filter_map(|r| Some((kinds.iter().position(|k| *k == r.kind)? as f64 + dx, r.arrival? as f64)))
                    .collect();
                ch.add(Series::points("", colour::lighten(col, 0.45), dots, 2.5));
            }
            ch.add(Series::points(format!("{m} pheromones"), col, pts, 5.0));
        }
        c.chart(Rect::new(pi as i32 * 540, 30, 540, 400), &ch);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(kind: &str, seed: u64, leader: &str, arrival: Option<u32>, path: f64) -> StudyRow {
        StudyRow { kind: kind.into(), seed, angle: 45.0, leader: leader.into(), arrival, path, straight: 50.0 }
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
        let t = table(&s);
        assert!(t.contains("| u | 2 | 55.0 | 0 of 2 | 2.20 | 90.0 | 1 of 2 |"), "{t}");
        // nothing to gain anywhere: said so
        let flat: Vec<StudyRow> = rows.iter().filter(|r| r.kind == "open" && r.seed == 1).cloned().collect();
        assert!(verdict(&summarise(&flat), (67, 102)).contains("help on none"));
        let stuck = vec![row("pit", 1, "vector", None, 10.0), row("pit", 1, "scalar", None, 10.0)];
        assert!(verdict(&summarise(&stuck), (67, 102)).contains("trapped on at least half the seeds of: pit (1 and 1 of 1)"));
    }

    #[test]
    fn the_figure_renders() {
        let rows = vec![row("open", 1, "vector", Some(40), 80.0), row("open", 1, "scalar", None, 80.0)];
        let c = figure(&rows, "study");
        assert!(c.encode_svg().unwrap().contains("map kind"));
        assert!(c.encode_png().is_ok());
    }
}
