//! The replay page of a run folder: `view.html`, one self-contained file (no network, the
//! script and the data inline) that shows the map, the UAVs and their trails, the targets,
//! the pheromone layers at every dumped step, targets found and coverage against step, and
//! the events near a time slider.
//!
//! Everything on the page is read from the folder's model files through
//! [`crate::analysis::folder`] (`world.json`, `scenario.toml`, `trajectories.csv`,
//! `metrics.csv`, `events.jsonl`, `fields/`, `fields-nav/`), so equivalent runs get the same
//! bytes; the only exception are the fault events of `events.jsonl` (`agent_*`, step, name
//! and agent only), which sit alone on the page's line `<script id="fault-events" ...>`.
//!
//! The same page, with `"live": true` and no recorded steps, is what `orchestrator watch`
//! serves; its script then appends the frames it receives (see `crate::watch`).

use crate::analysis::folder::{self, FolderError, LoggedEvent};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const TEMPLATE: &str = include_str!("view/page.html");
const SCRIPT: &str = include_str!("view/view.js");

/// The file name of the replay page in a run folder.
pub const FILE: &str = "view.html";

/// Why the page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error(transparent)]
    Folder(#[from] FolderError),
    #[error("{}: {reason}", path.display())]
    Inconsistent { path: PathBuf, reason: String },
    #[error("writing {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
}

/// Standard base64 with padding (the page decodes it with `atob`).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            s.push(if i <= c.len() { A[(n >> shift & 63) as usize] as char } else { '=' });
        }
    }
    s
}

fn f32s(v: impl IntoIterator<Item = f64>) -> String {
    let b: Vec<u8> = v.into_iter().flat_map(|x| (x as f32).to_le_bytes()).collect();
    base64(&b)
}

/// The map part of the page's data, from `world.json` and `scenario.toml`: what the live
/// page also needs before any step arrives.
pub fn world_data(dir: &Path) -> Result<Value, ViewError> {
    let w = folder::read_world(dir)?;
    let lambdas = folder::read_lambdas(dir)?;
    let table = folder::read_scenario_table(dir)?;
    let steps = folder::scenario_number(dir, &table, "steps").ok();
    let period = folder::scenario_number(dir, &table, "period").ok();
    let obstacles: Vec<i32> = w.obstacles.iter().flat_map(|c| [c[0], c[1]]).collect();
    Ok(json!({
        "version": 1,
        "live": false,
        "scenario": w.scenario,
        "seed": w.seed,
        "width": w.width,
        "height": w.height,
        "obstacles": obstacles,
        "targets": w.targets.iter().map(|t| [t.id as i64, t.x as i64, t.y as i64]).collect::<Vec<_>>(),
        // as floats, as the page has always had them
        "region": w.target_region.map(|r| {
            let f = f64::from;
            json!({"x": f(r.x), "y": f(r.y), "w": f(r.w), "h": f(r.h), "cx": f(r.centre[0]), "cy": f(r.centre[1])})
        }),
        "leader": w.leader,
        "uavs": w.uavs.len(),
        "starts": w.uavs.iter().map(|u| [f64::from(u.x), f64::from(u.y)]).collect::<Vec<_>>(),
        "lambdas": [lambdas.ta, lambdas.th, lambdas.tr],
        "planned_steps": steps,
        "period": period,
        "last": 0,
        "modes": [],
        "pos_type": "i16",
        "pos": "", "head": "", "mode": "", "found": "", "coverage": "",
        "events": [],
        "fields": [],
    }))
}

/// Events as the page's compact rows `[step, kind, a, b, c]`: kind 0 found (target, uav),
/// 1 revisited (target, uav, response), 2 revisit signal (target), 3 obstacle marked
/// (x, y, uav), 4 leader arrived (uav).
pub fn event_row(e: &LoggedEvent) -> [i64; 5] {
    match *e {
        LoggedEvent::Found { step, target, uav } => [step as i64, 0, target as i64, uav as i64, 0],
        LoggedEvent::Revisited { step, target, uav, response } => [step as i64, 1, target as i64, uav as i64, response as i64],
        LoggedEvent::Signal { step, target } => [step as i64, 2, target as i64, 0, 0],
        LoggedEvent::ObstacleMarked { step, x, y, uav } => [step as i64, 3, x as i64, y as i64, uav as i64],
        LoggedEvent::LeaderArrived { step, uav } => [step as i64, 4, uav as i64, 0, 0],
    }
}

/// One dumped step's layers for the page (f32, row-major, `y` outer).
pub fn field_layers(step: u32, f: &folder::Fields, l: folder::Lambdas, nav: Option<&[f64]>) -> Value {
    json!({
        "step": step,
        "target": f32s(f.target.iter().copied()),
        "obstacle": f32s(f.obstacle.iter().copied()),
        "path": f32s(f.path.iter().copied()),
        "sum": f32s(f.weighted(l)),
        "nav": nav.map(|n| f32s(n.iter().copied())),
    })
}

/// The whole replay data of a run folder, and its fault events (kept apart).
pub fn replay_data(dir: &Path) -> Result<(Value, Value), ViewError> {
    let mut d = world_data(dir)?;
    let w = folder::read_world(dir)?;
    let traj = folder::read_trajectories(dir, &w)?;
    let heads = folder::read_headings(dir)?;
    let metrics = folder::read_metrics(dir)?;
    let log = folder::read_event_log(dir)?;
    let lambdas = folder::read_lambdas(dir)?;
    let tpath = dir.join("trajectories.csv");
    let n = traj.paths.len().max(w.uavs.len());
    let last = traj.last_step().max(metrics.last().map_or(0, |m| m.step)) as usize;
    let cells = traj.paths.iter().flatten().all(|p| p.x.fract() == 0.0 && p.y.fract() == 0.0 && p.x.abs() < 32000.0 && p.y.abs() < 32000.0);
    // Dense (step, uav) arrays; an absent UAV (lost, or never listed) is NaN / i16::MIN / 255.
    let slots = (last + 1) * n;
    let mut xy = vec![f64::NAN; 2 * slots];
    let mut head = vec![255u8; slots];
    let mut mode = vec![255u8; slots];
    for (k, path) in traj.paths.iter().enumerate() {
        let hk = heads.get(k).map(Vec::as_slice).unwrap_or(&[]);
        if hk.len() != path.len() {
            return Err(ViewError::Inconsistent {
                path: tpath,
                reason: format!("uav {k}: {} headings for {} positions", hk.len(), path.len()),
            });
        }
        for (p, h) in path.iter().zip(hk) {
            let i = p.step as usize * n + k;
            xy[2 * i] = p.x;
            xy[2 * i + 1] = p.y;
            head[i] = *h;
            mode[i] = p.mode.min(254) as u8;
        }
    }
    let pos = if cells {
        let b: Vec<u8> = xy.iter().flat_map(|v| if v.is_nan() { i16::MIN } else { *v as i16 }.to_le_bytes()).collect();
        base64(&b)
    } else {
        f32s(xy.iter().copied())
    };
    let mut found = vec![0u16; last + 1];
    let mut coverage = vec![f64::NAN; last + 1];
    coverage[0] = 0.0;
    for m in &metrics {
        found[m.step as usize] = m.targets_found.min(u16::MAX as u32) as u16;
        coverage[m.step as usize] = m.coverage;
    }
    let found_b: Vec<u8> = found.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut fields = Vec::new();
    for s in folder::field_steps(dir)? {
        let f = folder::read_fields(dir, s, w.width, w.height)?;
        let nav = folder::read_nav_field(dir, s, w.width, w.height)?;
        fields.push(field_layers(s, &f, lambdas, nav.as_deref()));
    }
    d["last"] = json!(last);
    d["uavs"] = json!(n);
    d["modes"] = json!(traj.modes);
    d["pos_type"] = json!(if cells { "i16" } else { "f32" });
    d["pos"] = json!(pos);
    d["head"] = json!(base64(&head));
    d["mode"] = json!(base64(&mode));
    d["found"] = json!(base64(&found_b));
    d["coverage"] = json!(f32s(coverage));
    d["events"] = json!(log.model.iter().map(event_row).collect::<Vec<_>>());
    d["fields"] = json!(fields);
    let faults = json!(log.faults.iter().map(|f| json!([f.step, f.event, f.agent])).collect::<Vec<_>>());
    Ok((d, faults))
}

/// JSON that is safe inside an inline `<script>`, whatever its strings hold: `<`, `>` and `&`
/// become `\u003c`, `\u003e` and `\u0026` (so neither `</script`, `<!--` nor `<script` can
/// appear and switch the HTML parser's state), and U+2028/U+2029 become `\u2028`/`\u2029`.
/// Outside strings JSON holds none of these characters, so the value reads back the same.
pub fn script_json(v: &Value) -> String {
    let text = v.to_string();
    let mut out = String::with_capacity(text.len() + 16);
    for c in text.chars() {
        match c {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            '\u{2028}' => out.push_str("\\u2028"),
            '\u{2029}' => out.push_str("\\u2029"),
            c => out.push(c),
        }
    }
    out
}

/// The page for `data` (see [`replay_data`], [`world_data`]) and `faults`.
pub fn page(data: &Value, faults: &Value) -> String {
    let title = format!(
        "swarm: {} seed {}",
        data["scenario"].as_str().unwrap_or("run"),
        data["seed"].as_u64().map_or("?".to_string(), |s| s.to_string())
    );
    let title: String = title.chars().filter(|c| !matches!(c, '<' | '>' | '&')).collect();
    // Fill the template's markers in order, never searching what was already inserted.
    let mut out = String::with_capacity(TEMPLATE.len() + SCRIPT.len() + 1024);
    let mut rest = TEMPLATE;
    for (marker, value) in [
        ("__TITLE__", title.clone()),
        ("__TITLE__", title),
        ("__DATA__", script_json(data)),
        ("__FAULTS__", script_json(faults)),
        ("__SCRIPT__", SCRIPT.to_string()),
    ] {
        let i = rest.find(marker).expect("the template holds every marker");
        out.push_str(&rest[..i]);
        out.push_str(&value);
        rest = &rest[i + marker.len()..];
    }
    out.push_str(rest);
    out
}

/// Write `dir/view.html` from the folder's files; returns its path.
pub fn write_view(dir: &Path) -> Result<PathBuf, ViewError> {
    let (data, faults) = replay_data(dir)?;
    let p = dir.join(FILE);
    std::fs::write(&p, page(&data, &faults)).map_err(|e| ViewError::Write { path: p.clone(), source: e })?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn script_json_holds_no_markup_and_reads_back_the_same() {
        let v = json!({"name": "<!--<script>&</script>\u{2028}\u{2029}>", "n": [1, 2.5], "ok": "plain"});
        let s = script_json(&v);
        for bad in ['<', '>', '&', '\u{2028}', '\u{2029}'] {
            assert!(!s.contains(bad), "{bad:?} in {s}");
        }
        assert_eq!(serde_json::from_str::<Value>(&s).unwrap(), v);
    }

    #[test]
    fn base64_matches_the_standard() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(&[0xff, 0xfe, 0x00, 0x80]), "//4AgA==");
    }

    #[test]
    fn the_page_is_one_file_with_no_network_and_no_closing_script_in_data() {
        let data = json!({"scenario": "a</script><b", "seed": 3});
        let p = page(&data, &json!([[4, "agent_died", "uav 1"]]));
        assert!(!p.contains("a</script>"));
        assert!(p.contains("a\\u003c/script\\u003e\\u003cb"));
        for bad in ["http://", "https://", "src=\"", "<link", "@import", "fetch("] {
            assert!(!p.contains(bad), "the page holds `{bad}`");
        }
        let fault_lines: Vec<&str> = p.lines().filter(|l| l.contains("id=\"fault-events\"")).collect();
        assert_eq!(fault_lines.len(), 1);
        assert!(fault_lines[0].contains("agent_died"));
    }
}
