//! What the fuzz targets do with one input, as plain functions: `fuzz_targets/*.rs` hand
//! them libFuzzer's inputs (launch-scripts/fuzz.sh). A panic anywhere is a finding.
//!
//! - [`decode`]: the input as a message of every type the processes exchange, raw and
//!   behind a valid header (so that the fuzzer reaches the bodies at once).
//! - [`scenario`]: the input as a TOML scenario, and as a `--param key=value` override.
//! - [`folder`]: the input as one file of a run folder, read back by the readers of
//!   `orchestrator/src/analysis/folder.rs`.

use msgs::view::{ViewFields, ViewFrame};
use msgs::{Beacon, Control, Hello, RunConfig, Scenario, Stamped, TileId, ToOrchestrator, UavRequest};
use orchestrator::analysis::folder;
use std::path::PathBuf;

const RUN: u64 = 0x5157_4152_4d00_0001;

/// Decode `bytes` as every message type; anything that decodes encodes and decodes again.
fn every_type(bytes: &[u8]) {
    fn one<T: serde::Serialize + serde::de::DeserializeOwned>(bytes: &[u8]) {
        if let Ok(v) = msgs::decode::<T>(RUN, bytes) {
            let again = msgs::encode(RUN, &v);
            assert!(msgs::decode::<T>(RUN, &again).is_ok(), "a decoded message re-encodes to bytes that do not decode");
        }
    }
    one::<Hello>(bytes);
    one::<RunConfig>(bytes);
    one::<Control>(bytes);
    one::<ToOrchestrator>(bytes);
    one::<Stamped<UavRequest>>(bytes);
    // the field payloads (msgs::layout): what parses writes back to the same bytes
    if let Ok(w) = msgs::layout::WindowRef::parse(RUN, bytes) {
        assert_eq!(msgs::layout::window_bytes(RUN, w.epoch, &w.to_window()), bytes, "a parsed window writes back to other bytes");
    }
    if let Ok(m) = msgs::layout::ExchangeRef::parse(RUN, bytes) {
        if let Ok(strips) = m.strips().map(|s| s.map(|s| s.to_strip())).collect::<Result<Vec<_>, _>>() {
            let stamp = msgs::layout::Stamp { run: RUN, epoch: m.epoch, step: m.step };
            let again = msgs::layout::exchange_bytes(stamp, m.exchange, m.from, &m.moves, &strips);
            assert!(msgs::layout::ExchangeRef::parse(RUN, &again).is_ok(), "a parsed exchange writes back to bytes that do not parse");
        }
        let _ = m.strips_for(TileId::new(0, 0)).count();
    }
    one::<Stamped<Beacon>>(bytes);
    one::<ViewFrame>(bytes);
    one::<ViewFields>(bytes);
    one::<u64>(bytes); // a tile's progress (msgs/src/progress.rs)
}

/// `msgs::decode` and the layout readers for every message type. An odd first byte puts a
/// valid postcard header (version, this run) before the rest; a first byte of 2 or 4 a valid
/// layout header of a window or an exchange, with the right length.
pub fn decode(data: &[u8]) {
    match data.split_first() {
        Some((b, rest)) if b % 2 == 1 => {
            let mut bytes = msgs::encode(RUN, &());
            bytes.extend_from_slice(rest);
            every_type(&bytes);
        }
        Some((&b @ (2 | 4), rest)) => {
            let mut bytes = msgs::PROTOCOL_VERSION.to_le_bytes().to_vec();
            bytes.extend([b / 2, rest.first().map_or(0, |f| f % 2), 0, 0, 0, 0]);
            bytes.extend(RUN.to_le_bytes());
            bytes.extend(7u32.to_le_bytes());
            bytes.extend(((msgs::layout::HEADER + rest.len().saturating_sub(1)) as u32).to_le_bytes());
            bytes.extend_from_slice(rest.get(1..).unwrap_or(&[]));
            every_type(&bytes);
        }
        _ => every_type(data),
    }
}

/// The scenario parser: a scenario that parses is valid, serialises, and reads back equal;
/// the first line is also tried as a `--param key=value` override of each preset.
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(s) = Scenario::from_toml(text, "fuzz") {
        s.validate().expect("a parsed scenario is valid");
        let back = Scenario::from_toml(&s.to_toml(), "fuzz: written back").expect("a valid scenario reads back");
        assert_eq!(back, s, "a scenario changed through TOML");
    }
    if let Some((key, value)) = text.lines().next().and_then(|l| l.split_once('=')) {
        for name in msgs::scenario::PRESETS {
            let preset = Scenario::preset(name).expect("a preset");
            if let Ok(s) = preset.with_param(key.trim(), value.trim()) {
                s.validate().expect("an override is checked");
                let _ = s.to_toml();
            }
        }
    }
}

/// A folder of this process for [`folder`] (on `/dev/shm` where there is one).
fn scratch() -> PathBuf {
    let base = if std::path::Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
    let d = base.join(format!("swarm-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(d.join("fields")).expect("a scratch folder");
    std::fs::create_dir_all(d.join("fields-nav")).expect("a scratch folder");
    d
}

/// The run-folder readers. The first byte picks the file; for the per-cell files the next
/// byte is the map size the caller passes (as read from `world.json`: 1..=16 a side); the
/// rest is the file's content. What reads back is used as the pictures use it.
pub fn folder(data: &[u8]) {
    thread_local!(static DIR: PathBuf = scratch());
    let Some((&sel, content)) = data.split_first() else { return };
    let which = sel % 8;
    let (dims, content) = match (which, content.split_first()) {
        (7, Some((&dims, rest))) => (dims, rest),
        (7, None) => return,
        _ => (0, content),
    };
    let (w, h) = (i32::from(dims & 15) + 1, i32::from(dims >> 4) + 1);
    let file = match which {
        0 => "world.json",
        1 | 2 => "trajectories.csv",
        3 => "metrics.csv",
        4 => "events.jsonl",
        5 => "scenario.toml",
        6 => "summary.json",
        _ if sel & 0x80 == 0 => "fields/step_000001.csv",
        _ => "fields-nav/step_000001.csv",
    };
    DIR.with(|d| {
        std::fs::write(d.join(file), content).expect("writing the scratch file");
        read(d, which, w, h);
        let _ = std::fs::remove_file(d.join(file));
    });
}

fn read(d: &std::path::Path, which: u8, w: i32, h: i32) {
    match which {
        0 => {
            if let Ok(world) = folder::read_world(d) {
                let mask = world.obstacle_mask();
                assert_eq!(mask.len(), (world.width * world.height) as usize);
                let _ = world.layer();
            }
        }
        1 | 2 => {
            // a 16x16 map without a UAV list (any id is taken), as world.json could say
            let world = orchestrator::schema::World {
                free_cells: None,
                height: 16,
                leader: None,
                leader_mode: None,
                obstacle_areas: Vec::new(),
                obstacles: Vec::new(),
                period: None,
                scenario: None,
                sd: None,
                seed: None,
                target_region: None,
                targets: Vec::new(),
                uavs: Vec::new(),
                width: 16,
            };
            if let Ok(t) = folder::read_trajectories(d, &world) {
                let last = t.last_step();
                for k in 0..t.paths.len().min(64) {
                    let _ = t.upto(k, last);
                    let _ = t.ever(k, "leader");
                }
            }
            let _ = folder::read_headings(d);
        }
        3 => {
            let _ = folder::read_metrics(d);
        }
        4 => {
            let _ = folder::read_events(d);
            let _ = folder::read_event_log(d);
        }
        5 => {
            if let Ok(t) = folder::read_scenario_table(d) {
                let _ = folder::scenario_number(d, &t, "sd");
            }
            let _ = folder::read_lambdas(d);
        }
        6 => {
            let _ = folder::read_summary(d);
        }
        _ => {
            let _ = folder::field_steps(d);
            if let Ok(f) = folder::read_fields(d, 1, w, h) {
                let _ = f.weighted(folder::Lambdas { ta: 1.0, th: -0.3, tr: 0.3 });
            }
            let _ = folder::read_nav_field(d, 1, w, h);
        }
    }
}
