//! `orchestrator nav-study`: the leader's arrival with vector and with scalar pheromones over
//! a family of navigation maps drawn from a seed (docs/MODEL.md section 5, "The study").
//!
//! Every map is nav-100 (100x100, Table 2, the same leader, followers and guiding field)
//! with its walls and random areas replaced by those of the map kind, and its 20x20 target
//! region moved so that its centre lies 70 cells from the leader's start at the kind's angle.
//! Maps are plain scenarios (fixed `obstacles`, `random_obstacles`, `region_*`, `targets`):
//! no new scenario key, and each one can be re-run with `orchestrator run`.

use super::compare::{leader_flight, parallel};
use crate::analysis::nav_study::{StudyRow, HEADER};
use msgs::scenario::{nav_100, LeaderMode, ObstacleArea};
use msgs::Scenario;
use std::path::{Path, PathBuf};

/// The map kinds, in report order, with what each varies.
pub const KINDS: [(&str, &str); 8] = [
    ("open-0", "no obstacles, region due east of the start"),
    ("open-22", "no obstacles, region at 22.5 degrees (between two sector axes)"),
    ("open-45", "no obstacles, region at 45 degrees (on a sector axis)"),
    ("sparse", "8 random areas of 3-8 cells a side, angle drawn in 0-90 degrees"),
    ("dense", "30 random areas, angle drawn in 0-90 degrees"),
    ("u-shape", "a U of 2-cell walls opening toward the start across the straight line, region due east, 4 random areas"),
    ("pocket", "an L-shaped corner (concave toward the start) across the diagonal, region at 45 degrees, 4 random areas"),
    ("corridor", "a wall across the whole map with a 6-cell corridor 12 cells long off the straight line, region due east"),
];

/// Distance from the leader's start to the region's centre (cells).
pub const DISTANCE: f64 = 70.0;

/// splitmix64 step: the study's own draws (angles, shapes), from the kind and the seed.
fn mix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn area(x: i32, y: i32, w: i32, h: i32) -> ObstacleArea {
    ObstacleArea { x, y, w, h }
}

/// The scenario of map `kind` for `seed` and its angle in degrees; an unknown kind is an
/// error naming it and the known ones.
pub fn map(kind: &str, seed: u64, steps: u32) -> Result<(Scenario, f64), String> {
    let index = KINDS
        .iter()
        .position(|k| k.0 == kind)
        .ok_or_else(|| format!("map kind `{kind}` is not one of {}", KINDS.iter().map(|k| k.0).collect::<Vec<_>>().join(", ")))?;
    let mut st = seed ^ (0x6e61_7673_7475_6479 ^ index as u64); // "navstudy"
    let mut uniform = |n: u64| mix(&mut st) % n.max(1);
    let base = nav_100();
    let drawn_angle = 2.5 * uniform(37) as f64; // 0, 2.5, ... 90 degrees
    let angle = match kind {
        "open-0" | "u-shape" | "corridor" => 0.0,
        "open-22" => 22.5,
        "open-45" | "pocket" => 45.0,
        _ => drawn_angle,
    };
    let start = (base.uavs[0].x as f64, base.uavs[0].y as f64);
    let rad = angle.to_radians();
    let (cx, cy) = ((start.0 + DISTANCE * rad.cos()).round() as i32, (start.1 + DISTANCE * rad.sin()).round() as i32);
    let mut s = base.clone();
    s.name = format!("nav-study-{kind}");
    s.seed = seed;
    s.steps = steps;
    s.region_x = cx - s.region_w / 2;
    s.region_y = cy - s.region_h / 2;
    // the six targets keep their places within the region
    s.targets = base.targets.iter().map(|t| [t[0] - base.region_x + s.region_x, t[1] - base.region_y + s.region_y]).collect();
    s.obstacles.clear();
    s.random_obstacles = match kind {
        "sparse" => 8,
        "dense" => 30,
        "u-shape" | "pocket" => 4,
        _ => 0,
    };
    // where along the straight line a shape sits (40-60 %), and its size
    let along = 0.4 + 0.05 * uniform(5) as f64;
    let (px, py) = ((start.0 + along * (cx as f64 - start.0)) as i32, (start.1 + along * (cy as f64 - start.1)) as i32);
    let side = 12 + 2 * uniform(3) as i32; // 12, 14, 16
    let shift = uniform(9) as i32 - 4; // the line hits the shape off its middle by up to 4 cells
    match kind {
        "u-shape" => {
            // opening west (toward the start): north and south arms, east base
            let (x0, y0) = (px - side / 2, py + shift - side / 2);
            s.obstacles = vec![area(x0, y0 + side - 2, side, 2), area(x0, y0, side, 2), area(x0 + side - 2, y0, 2, side)];
        }
        "pocket" => {
            // an L: a wall along the north and one along the east of a square, concave toward the south-west
            let (x0, y0) = (px + shift - side / 2, py - shift - side / 2);
            s.obstacles = vec![area(x0, y0 + side - 2, side, 2), area(x0 + side - 2, y0, 2, side)];
        }
        "corridor" => {
            // a wall across the map at x = px with a gap of 6 cells whose centre is 15-30 cells
            // north or south of the line, and two walls along the gap 12 cells east: a corridor
            let off = (15 + uniform(16) as i32) * if uniform(2) == 0 { 1 } else { -1 };
            let gap = (cy + off - 3).clamp(2, s.height - 8);
            s.obstacles = vec![
                area(px, 0, 2, gap),
                area(px, gap + 6, 2, s.height - gap - 6),
                area(px + 2, gap - 2, 12, 2),
                area(px + 2, gap + 6, 12, 2),
            ];
        }
        _ => {}
    }
    s.validate().map_err(|e| format!("map kind `{kind}` seed {seed}: {e}"))?;
    Ok((s, angle))
}

/// Every flight of the study: each kind, seeds `1..=seeds`, both modes, on `jobs` threads;
/// in the order kind, seed, mode.
pub fn study(kinds: &[String], seeds: u64, steps: u32, jobs: usize) -> Result<Vec<StudyRow>, String> {
    let mut maps = Vec::new();
    for k in kinds {
        for seed in 1..=seeds {
            let (s, angle) = map(k, seed, steps)?;
            for (m, mode) in [("vector", LeaderMode::Vector), ("scalar", LeaderMode::Scalar)] {
                let mut s = s.clone();
                s.leader = mode;
                maps.push((k.clone(), seed, angle, m, s));
            }
        }
    }
    Ok(parallel(&maps, jobs, |(k, seed, angle, m, s)| {
        let f = leader_flight(s);
        StudyRow {
            kind: k.clone(),
            seed: *seed,
            angle: *angle,
            leader: m.to_string(),
            arrival: f.arrival,
            path: f.path,
            straight: f.straight,
        }
    }))
}

/// Write `out/study.csv`, `out/nav-study.png` and `out/nav-study.svg`; returns the CSV's path.
pub fn write(out: &Path, rows: &[StudyRow], title: &str) -> anyhow::Result<PathBuf> {
    use anyhow::Context;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let p = out.join("study.csv");
    let text: String = std::iter::once(HEADER.to_string()).chain(rows.iter().map(StudyRow::csv)).map(|l| l + "\n").collect();
    std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
    crate::analysis::nav_study::figure(rows, title).save(out, "nav-study")?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_a_valid_map_at_its_angle_and_distance() {
        for (k, _) in KINDS {
            for seed in [1, 2, 7] {
                let (s, angle) = map(k, seed, 300).unwrap();
                let c = s.region_centre();
                let (dx, dy) = (c.x as f64 - 14.0, c.y as f64 - 14.0);
                assert!(((dx * dx + dy * dy).sqrt() - DISTANCE).abs() < 2.0, "{k} {seed}: centre {c:?}");
                assert!((dy.atan2(dx).to_degrees() - angle).abs() < 2.0, "{k} {seed}: angle {angle}");
                assert_eq!(s.targets.len(), 6);
                assert!(s.targets.iter().all(|t| s.region().contains(msgs::Cell::new(t[0], t[1]))), "{k}");
            }
        }
        // the shapes depend on the seed, and the same seed gives the same map
        assert_ne!(map("u-shape", 1, 300).unwrap().0.obstacles, map("u-shape", 2, 300).unwrap().0.obstacles);
        assert_eq!(map("corridor", 3, 300).unwrap(), map("corridor", 3, 300).unwrap());
        let e = map("maze", 1, 300).unwrap_err();
        assert!(e.contains("`maze`") && e.contains("corridor"), "{e}");
    }

    #[test]
    fn bad_requests_name_the_option_and_value() {
        let ok = StudyRequest { kinds: Some("open-0, corridor".into()), seeds: 2, steps: 100, jobs: 1 };
        assert_eq!(ok.check().unwrap(), ["open-0", "corridor"]);
        assert_eq!(StudyRequest { kinds: None, ..ok.clone() }.check().unwrap().len(), KINDS.len());
        let e = StudyRequest { kinds: Some("open-0,maze".into()), ..ok.clone() }.check().unwrap_err();
        assert!(e.contains("--kinds") && e.contains("`maze`"), "{e}");
        let e = StudyRequest { seeds: 0, ..ok.clone() }.check().unwrap_err();
        assert!(e.contains("--seeds 0"), "{e}");
        let e = StudyRequest { steps: 0, ..ok }.check().unwrap_err();
        assert!(e.contains("--steps 0"), "{e}");
    }

    #[test]
    fn the_u_shape_lies_across_the_straight_line() {
        let (s, _) = map("u-shape", 4, 300).unwrap();
        let mask = s.obstacle_mask();
        let c = s.region_centre();
        // the east base of the U blocks the row of the start somewhere between start and region
        let blocked = (15..c.x).any(|x| (c.y - 6..=c.y + 6).any(|y| mask[(y * s.width + x) as usize]));
        assert!(blocked, "{:?}", s.obstacles);
    }

    #[test]
    fn a_small_study_measures_both_modes() {
        let rows = study(&["open-45".to_string()], 1, 120, 2).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].leader.as_str(), rows[1].leader.as_str()), ("vector", "scalar"));
        for r in &rows {
            let a = r.arrival.expect("on an open map both leaders arrive");
            // at rho = 2 the leader needs at least straight / 2 steps, and flies no shorter than the line
            assert!(a as f64 >= r.straight / 2.0 - 1.0, "{r:?}");
            assert!(r.path >= r.straight - 6.0, "{r:?}");
        }
    }
}

/// What `orchestrator nav-study` was asked for, checked by [`StudyRequest::check`].
#[derive(Debug, Clone)]
pub struct StudyRequest {
    /// Comma-separated map kinds; None: all of [`KINDS`].
    pub kinds: Option<String>,
    pub seeds: u64,
    pub steps: u32,
    pub jobs: usize,
}

impl StudyRequest {
    /// The kinds to run, or an error naming the bad option and value (exit 2).
    pub fn check(&self) -> Result<Vec<String>, String> {
        if self.seeds < 1 {
            return Err(format!("--seeds {}: must be at least 1", self.seeds));
        }
        if self.steps < 1 {
            return Err(format!("--steps {}: must be at least 1", self.steps));
        }
        let kinds: Vec<String> = match &self.kinds {
            None => KINDS.iter().map(|k| k.0.to_string()).collect(),
            Some(list) => list.split(',').map(|k| k.trim().to_string()).collect(),
        };
        for k in &kinds {
            if !KINDS.iter().any(|x| x.0 == k) {
                return Err(format!("--kinds: map kind `{k}` is not one of {}", KINDS.iter().map(|k| k.0).collect::<Vec<_>>().join(", ")));
            }
        }
        Ok(kinds)
    }
}

/// The study as text for the terminal: the summary table and the verdict.
pub fn render(rows: &[StudyRow]) -> String {
    let sums = crate::analysis::nav_study::summarise(rows);
    let mut s = crate::analysis::nav_study::table(&sums);
    s += "\n";
    s += &crate::analysis::nav_study::verdict(&sums, super::compare::PAPER_ARRIVAL);
    s += "\n";
    s
}
