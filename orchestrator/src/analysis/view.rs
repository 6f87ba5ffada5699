//! The replay page of a run folder: `view.html`, one self-contained file (no network, the
//! script and the data inline) that shows the map, the UAVs and their trails, the targets,
//! the pheromone layers through the run (the display copy of `field-frames.bin`, and the
//! exact fields of every dumped step), the tiles and their faults, targets found and
//! coverage against step, and the events near a time slider.
//!
//! Everything on the page is read from the folder's model files through
//! [`crate::analysis::folder`] (`world.json`, `scenario.toml`, `trajectories.csv`,
//! `metrics.csv`, `events.jsonl`, `fields/`, `fields-nav/`, `field-frames.bin`), so
//! equivalent runs get the same bytes; the only exception is how the run was executed: its
//! fault events (`agent_*` of `events.jsonl`) and its tiles and hosts (`summary.json`,
//! `agents.json`), which sit alone on the page's line `<script id="fault-events" ...>`.
//!
//! The page stays within a size budget for any run length: past [`TRACK_BUDGET`] bytes of
//! positions it keeps every k-th step, past [`EVENTS_MAX`] events every k-th revisit
//! cycle of each target, and the frames keep within [`crate::frames::FRAME_BUDGET`]; the
//! page says what it thinned.
//!
//! The same page, with `"live": true` and no recorded steps, is what `orchestrator watch`
//! serves; its script then appends the frames it receives (see `crate::watch`).

use crate::analysis::folder::{self, FolderError, LoggedEvent};
use crate::frames;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const TEMPLATE: &str = include_str!("view/page.html");
const SCRIPT: &str = include_str!("view/view.js");

/// The file name of the replay page in a run folder.
pub const FILE: &str = "view.html";
/// The most bytes of per-step data (positions, headings, modes, found, coverage) a page
/// carries before it keeps every k-th step only.
pub const TRACK_BUDGET: usize = 8 << 20;
/// The most model events a page lists before it keeps every k-th revisit cycle.
pub const EVENTS_MAX: usize = 100_000;

/// Why the page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error(transparent)]
    Folder(#[from] FolderError),
    #[error("{}: {reason}", path.display())]
    Inconsistent { path: PathBuf, reason: String },
    #[error("writing {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Frames(#[from] frames::FramesError),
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
        "stride": 1,
        "notes": [],
        "incomplete": false,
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
/// `incomplete`: the folder is not a complete run folder (the page says so).
pub fn replay_data(dir: &Path, incomplete: bool) -> Result<(Value, Value, Value), ViewError> {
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
    let mut notes: Vec<String> = Vec::new();
    let stride = stride_for(last, n);
    let rows = last / stride + 1;
    if stride > 1 {
        notes.push(format!("every {stride}th step of {last} is shown (a page of a long run keeps within its size budget)"));
    }
    let cells = traj.paths.iter().flatten().all(|p| p.x.fract() == 0.0 && p.y.fract() == 0.0 && p.x.abs() < 32000.0 && p.y.abs() < 32000.0);
    // Dense (step, uav) arrays; an absent UAV (lost, or never listed) is NaN / i16::MIN / 255.
    let slots = rows * n;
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
            if !(p.step as usize).is_multiple_of(stride) {
                continue;
            }
            let i = p.step as usize / stride * n + k;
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
    let mut found = vec![0u16; rows];
    let mut coverage = vec![f64::NAN; rows];
    coverage[0] = 0.0;
    for m in metrics.iter().filter(|m| (m.step as usize).is_multiple_of(stride)) {
        found[m.step as usize / stride] = m.targets_found.min(u16::MAX as u32) as u16;
        coverage[m.step as usize / stride] = m.coverage;
    }
    let found_b: Vec<u8> = found.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut fields = Vec::new();
    for s in folder::field_steps(dir)? {
        let f = folder::read_fields(dir, s, w.width, w.height)?;
        let nav = folder::read_nav_field(dir, s, w.width, w.height)?;
        fields.push(field_layers(s, &f, lambdas, nav.as_deref()));
    }
    let frames = frames::read(dir, w.width, w.height)?;
    if frames.as_ref().is_some_and(|f| f.partial) {
        notes.push("the last field frame was cut short (an interrupted run) and is left out".into());
    }
    let model = thin_events(&log.model, EVENTS_MAX);
    if model.len() < log.model.len() {
        notes.push(format!("{} of {} events are listed (every k-th revisit cycle of each target)", model.len(), log.model.len()));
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
    d["events"] = json!(model.iter().map(event_row).collect::<Vec<_>>());
    d["fields"] = json!(fields);
    d["stride"] = json!(stride);
    if incomplete {
        notes.push(if dir.join("summary.json").is_file() {
            "incomplete: the folder has no complete.json (its pictures were not all written)".to_string()
        } else {
            format!("incomplete: the run stopped after step {last} (interrupted or failed: no summary.json)")
        });
    }
    d["incomplete"] = json!(incomplete);
    d["notes"] = json!(notes);
    let faults: Vec<Value> = log.faults.iter().map(|f| json!([f.step, f.event, f.agent, f.recovery_ms])).collect();
    let execution = json!({"faults": faults, "network": network(dir, &w)});
    Ok((d, execution, frames_data(frames.as_ref())))
}

/// The page keeps every k-th step of a run of `last` steps and `uavs` UAVs: 1 within
/// [`TRACK_BUDGET`] (a step is `uavs` positions of 4 bytes at most, headings and modes, and
/// found and coverage).
pub fn stride_for(last: usize, uavs: usize) -> usize {
    let per_step = uavs * 6 + 6;
    ((last + 1) * per_step).div_ceil(TRACK_BUDGET).max(1)
}

/// The field frames as the page reads them: their steps, layer names, map size and bytes
/// (base64), for the page's block `<script id="field-frames">`.
pub fn frames_data(f: Option<&frames::Frames>) -> Value {
    match f {
        None => json!({"steps": [], "layers": [], "width": 0, "height": 0, "data": ""}),
        Some(f) => json!({
            "steps": f.steps,
            "layers": &frames::LAYERS[..f.layers],
            "width": f.width,
            "height": f.height,
            "data": base64(&f.bytes),
        }),
    }
}

/// At most `max` events: when there are more, every k-th revisit cycle (signal and revisit)
/// of each target is kept, and every other event.
pub fn thin_events(events: &[LoggedEvent], max: usize) -> Vec<LoggedEvent> {
    let cycles = events.iter().filter(|e| matches!(e, LoggedEvent::Signal { .. } | LoggedEvent::Revisited { .. })).count();
    if events.len() <= max || cycles == 0 {
        return events.to_vec();
    }
    let others = events.len() - cycles;
    let room = max.saturating_sub(others).max(2);
    let k = cycles.div_ceil(room).max(1);
    // a target's cycle number: its signals so far
    let mut signals: std::collections::HashMap<u32, usize> = Default::default();
    events
        .iter()
        .filter(|e| match **e {
            LoggedEvent::Signal { target, .. } => {
                let c = signals.entry(target).or_insert(0);
                *c += 1;
                (*c - 1).is_multiple_of(k)
            }
            LoggedEvent::Revisited { target, .. } => signals.get(&target).is_some_and(|c| (c - 1).is_multiple_of(k)),
            _ => true,
        })
        .copied()
        .collect()
}

/// The tiles and hosts of the run, as far as the folder says: `summary.json`'s tiling (or,
/// in a folder without one, `agents.json`'s place agents) and host count.
pub fn network(dir: &Path, w: &folder::World) -> Value {
    let summary = folder::read_summary(dir).ok();
    let runtime = summary.as_ref().and_then(|s| s.runtime.as_ref());
    let agents = folder::read_agents(dir).ok();
    let spec = runtime.and_then(|r| msgs::Tiling::parse_spec(r.tiles()).ok()).or_else(|| {
        let tiles = agents.as_ref()?.agents.iter().filter_map(|e| {
            let (x, y) = e.tile.as_ref()?.split_once(',')?;
            Some((x.parse().ok()?, y.parse().ok()?))
        });
        cut_of(tiles)
    });
    let multi = matches!(runtime, Some(crate::schema::Runtime::MultiProcess(_))) || agents.is_some();
    let hosts = match runtime {
        Some(crate::schema::Runtime::MultiProcess(m)) => m.hosts.as_ref().map_or(1, |h| h.hosts),
        _ => 1,
    };
    network_of(w.width, w.height, spec, hosts, multi)
}

/// The cut `(nx, ny)` that tiles `(tx, ty)` come from: the largest ids plus one.
pub fn cut_of(tiles: impl Iterator<Item = (u16, u16)>) -> Option<(i32, i32)> {
    tiles.fold(None, |c, (x, y)| {
        let (nx, ny) = c.unwrap_or((0, 0));
        Some((nx.max(i32::from(x) + 1), ny.max(i32::from(y) + 1)))
    })
}

/// The page's `network`: the tiles `[tx, ty, x0, y0, w, h, host]` of an `nx` x `ny` cut
/// and the host count (`tiles` empty when the cut is unknown or not a valid one).
pub fn network_of(width: i32, height: i32, spec: Option<(i32, i32)>, hosts: u16, multi: bool) -> Value {
    let tiles: Vec<Value> = spec
        .and_then(|(nx, ny)| msgs::Tiling::even(width, height, nx, ny, 1).ok())
        .map(|t| {
            t.tiles()
                .map(|id| {
                    let r = t.rect(id);
                    let host = msgs::hosts::tile_host(hosts, t.nx(), id);
                    json!([id.tx, id.ty, r.x0, r.y0, r.w, r.h, host])
                })
                .collect()
        })
        .unwrap_or_default();
    json!({"tiles": tiles, "hosts": hosts, "processes": multi})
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

/// The page for `data` (see [`replay_data`], [`world_data`]), `faults` (how the run was
/// executed) and `frames` ([`frames_data`]), each in its own block.
pub fn page(data: &Value, faults: &Value, frames: &Value) -> String {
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
        ("__FRAMES__", script_json(frames)),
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

/// Write `dir/view.html` from the folder's files; returns its path. `incomplete`: the folder
/// is not a complete run folder, and the page says so.
pub fn write_view(dir: &Path, incomplete: bool) -> Result<PathBuf, ViewError> {
    let (data, faults, frames) = replay_data(dir, incomplete)?;
    let p = dir.join(FILE);
    std::fs::write(&p, page(&data, &faults, &frames)).map_err(|e| ViewError::Write { path: p.clone(), source: e })?;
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
    fn a_long_run_is_thinned_to_the_budget_and_a_short_one_is_not() {
        assert_eq!(stride_for(10_000, 16), 1);
        assert_eq!(stride_for(3_000, 100), 1);
        for (last, uavs) in [(1_000_000, 16), (1_000_000, 100), (10_000_000, 8)] {
            let k = stride_for(last, uavs);
            let bytes = (last / k + 1) * (uavs * 6 + 6);
            assert!(k > 1 && bytes <= TRACK_BUDGET + uavs * 6 + 6, "{last} steps, {uavs} uavs: every {k}th, {bytes} bytes");
            // and not thinner than it must be
            assert!((last / (k - 1) + 1) * (uavs * 6 + 6) > TRACK_BUDGET, "{last} steps, {uavs} uavs: every {k}th is too thin");
        }
    }

    #[test]
    fn thinned_events_keep_whole_revisit_cycles_and_every_other_event() {
        let mut ev = vec![LoggedEvent::Found { step: 1, target: 0, uav: 0 }, LoggedEvent::Found { step: 2, target: 1, uav: 0 }];
        for c in 0..1000u32 {
            for target in 0..2 {
                ev.push(LoggedEvent::Signal { step: 10 + 10 * c, target });
                ev.push(LoggedEvent::Revisited { step: 15 + 10 * c, target, uav: 1, response: 5 });
            }
        }
        ev.push(LoggedEvent::ObstacleMarked { step: 3, x: 1, y: 2, uav: 0 });
        assert_eq!(thin_events(&ev, ev.len()), ev);
        let t = thin_events(&ev, 500);
        assert!(t.len() <= 500 && t.len() > 250, "{} events", t.len());
        // the others stay, and every kept signal has its revisit
        assert_eq!(t.iter().filter(|e| !matches!(e, LoggedEvent::Signal { .. } | LoggedEvent::Revisited { .. })).count(), 3);
        for target in 0..2 {
            let sig: Vec<u32> = t
                .iter()
                .filter_map(|e| match e {
                    LoggedEvent::Signal { step, target: x } if *x == target => Some(*step),
                    _ => None,
                })
                .collect();
            let rev: Vec<u32> = t
                .iter()
                .filter_map(|e| match e {
                    LoggedEvent::Revisited { step, target: x, .. } if *x == target => Some(*step - 5),
                    _ => None,
                })
                .collect();
            assert_eq!(sig, rev, "target {target}: signals and revisits of the kept cycles");
        }
    }

    #[test]
    fn the_network_covers_the_map_with_its_tiles_and_hosts() {
        let n = network_of(50, 30, Some((4, 2)), 2, true);
        let tiles = n["tiles"].as_array().unwrap();
        assert_eq!(tiles.len(), 8);
        let area: i64 = tiles.iter().map(|t| t[4].as_i64().unwrap() * t[5].as_i64().unwrap()).sum();
        assert_eq!(area, 50 * 30);
        // two hosts: the western two columns on host 0, the eastern on host 1
        for t in tiles {
            assert_eq!(t[6].as_u64().unwrap(), u64::from(t[0].as_u64().unwrap() >= 2), "{t}");
        }
        // an impossible cut gives no tiles rather than an error
        assert!(network_of(5, 5, Some((9, 9)), 1, true)["tiles"].as_array().unwrap().is_empty());
        assert!(network_of(5, 5, None, 1, false)["tiles"].as_array().unwrap().is_empty());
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
        let p = page(
            &data,
            &json!({"faults": [[4, "agent_died", "uav 1", null]], "network": network_of(4, 4, Some((2, 1)), 1, true)}),
            &frames_data(None),
        );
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
