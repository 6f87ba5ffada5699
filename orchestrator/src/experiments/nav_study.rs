//! `orchestrator nav-study`: the leader's arrival with vector and with scalar pheromones over
//! a family of navigation maps drawn from a seed (docs/MODEL.md section 5, "The study").
//!
//! Every map is nav-100 (100x100, Table 2, the same leader, followers and guiding field)
//! with its walls and random areas replaced by those of the map kind, and its 20x20 target
//! region moved so that its centre lies 70 cells from the leader's start at the kind's angle.
//! Maps are plain scenarios (fixed `obstacles`, `random_obstacles`, `region_*`, `targets`),
//! flown under each reading of Section 5 of [`MODELS`] (the `nav_*` keys), and each one can
//! be re-run with `orchestrator run`.

use super::compare::{leader_flight, parallel};
use crate::analysis::nav_study::{Example, ExampleFlight, StudyRow, HEADER};
use msgs::scenario::{nav_100, LeaderMode, NavField, NavFollow, NavModel, NavSight, ObstacleArea};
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

/// The readings of Section 5 the study flies, in report order: `printed` (the field over all
/// cells, sensors through walls, followers pulled straight), each grounded ingredient alone
/// (`field`: nav_field = free; `sight`: nav_sight = line; `follow`: nav_follow = field) and
/// `grounded` (all three; docs/MODEL.md, "Grounded navigation").
pub use crate::analysis::nav_study::MODELS;

/// `s` under study model `model` (one of [`MODELS`]).
pub fn with_model(s: &Scenario, model: &str) -> Scenario {
    let mut s = s.clone();
    (s.nav_model, s.nav_field, s.nav_sight, s.nav_follow) = (None, None, None, None);
    match model {
        "field" => s.nav_field = Some(NavField::Free),
        "sight" => s.nav_sight = Some(NavSight::Line),
        "follow" => s.nav_follow = Some(NavFollow::Field),
        "grounded" => s.nav_model = Some(NavModel::Grounded),
        _ => {}
    }
    s
}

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

/// Every flight of the study: each kind, seeds `1..=seeds`, each model, both modes, on
/// `jobs` threads; in the order kind, seed, model, mode.
pub fn study(kinds: &[String], models: &[String], seeds: u64, steps: u32, jobs: usize) -> Result<Vec<StudyRow>, String> {
    let mut maps = Vec::new();
    for k in kinds {
        for seed in 1..=seeds {
            let (s, angle) = map(k, seed, steps)?;
            for model in models {
                for (m, mode) in [("vector", LeaderMode::Vector), ("scalar", LeaderMode::Scalar)] {
                    let mut s = with_model(&s, model);
                    s.leader = mode;
                    maps.push((k.clone(), seed, angle, model.clone(), m, s));
                }
            }
        }
    }
    Ok(parallel(&maps, jobs, |(k, seed, angle, model, m, s)| {
        let f = leader_flight(s, true);
        StudyRow {
            kind: k.clone(),
            seed: *seed,
            angle: *angle,
            model: model.clone(),
            leader: m.to_string(),
            arrival: f.arrival,
            path: f.path,
            straight: f.straight,
            followers_in: f.followers_in,
        }
    }))
}

/// The map of the example figure: the first of `u-shape`, `corridor`, `pocket` the rows
/// hold, on the first seed where the printed vector leader is trapped and the grounded one
/// arrives (else the kind's first seed). None if the rows hold none of those kinds, or not
/// both models.
pub fn example_choice(rows: &[StudyRow]) -> Option<(String, u64)> {
    let has = |m: &str| rows.iter().any(|r| r.model == m);
    if !has("printed") || !has("grounded") {
        return None;
    }
    let kind = ["u-shape", "corridor", "pocket"].into_iter().find(|k| rows.iter().any(|r| r.kind == *k))?;
    let flight = |seed: u64, m: &str| rows.iter().find(|r| r.kind == kind && r.seed == seed && r.model == m && r.leader == "vector");
    let mut seeds: Vec<u64> = rows.iter().filter(|r| r.kind == kind).map(|r| r.seed).collect();
    seeds.dedup();
    let seed = seeds
        .iter()
        .copied()
        .find(|&x| flight(x, "printed").is_some_and(|r| r.arrival.is_none()) && flight(x, "grounded").is_some_and(|r| r.arrival.is_some()))
        .or(seeds.first().copied())?;
    Some((kind.to_string(), seed))
}

/// Fly map `kind`, `seed` with the vector leader under the printed and the grounded reading,
/// keeping the guiding field at the start and every UAV's path until the arrival.
pub fn example(kind: &str, seed: u64, steps: u32) -> Result<Example, String> {
    use crate::runtime::world::World;
    let (base, _) = map(kind, seed, steps)?;
    let mask = base.obstacle_mask();
    let obstacles = base.bounds().cells().filter(|&c| mask[base.bounds().index(c)]).map(|c| [c.x, c.y]).collect();
    let flights = ["printed", "grounded"]
        .iter()
        .map(|m| {
            let s = with_model(&base, m);
            let field = place_agent::tile::warmup(&s);
            let mut w = World::new(&s, &msgs::Tiling::single(s.width, s.height));
            let at = |u: &msgs::UavState| u.nav.map_or([u.cell.x as f64, u.cell.y as f64], |n| [n.pos.x, n.pos.y]);
            let mut paths: Vec<Vec<[f64; 2]>> = w.uavs().iter().map(|u| vec![at(u)]).collect();
            let mut arrival = None;
            for t in 1..=s.steps {
                let arrived = w.step(t, false).iter().any(|r| r.events.iter().any(|e| matches!(e, msgs::Event::LeaderArrived { .. })));
                for (p, u) in paths.iter_mut().zip(w.uavs()) {
                    p.push(at(u));
                }
                if arrived {
                    arrival = Some(t);
                    break;
                }
            }
            let leader = paths.remove(0);
            ExampleFlight { model: m.to_string(), arrival, field, leader, followers: paths }
        })
        .collect();
    let r = base.region();
    let c = base.region_centre();
    Ok(Example {
        kind: kind.into(),
        seed,
        width: base.width,
        height: base.height,
        obstacles,
        region: [r.x0, r.y0, r.w, r.h],
        centre: [c.x, c.y],
        flights,
    })
}

/// Write `out/study.csv`, `out/nav-study.png` and `out/nav-study.svg`, and with both the
/// printed and the grounded model, `out/example.json` and `out/example.{png,svg}`; returns
/// the CSV's path.
pub fn write(out: &Path, rows: &[StudyRow], title: &str, steps: u32) -> anyhow::Result<PathBuf> {
    use anyhow::Context;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let p = out.join("study.csv");
    let text: String = std::iter::once(HEADER.to_string()).chain(rows.iter().map(StudyRow::csv)).map(|l| l + "\n").collect();
    std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
    crate::analysis::nav_study::figure(rows, title).save(out, "nav-study")?;
    if let Some((kind, seed)) = example_choice(rows) {
        let e = example(&kind, seed, steps).map_err(anyhow::Error::msg)?;
        let j = out.join("example.json");
        std::fs::write(&j, serde_json::to_string(&e).context("encoding the example")?)
            .with_context(|| format!("writing {}", j.display()))?;
        crate::analysis::nav_study::example_figure(&e).save(out, "example")?;
    }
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
        let ok =
            StudyRequest { kinds: Some("open-0, corridor".into()), models: Some("printed,grounded".into()), seeds: 2, steps: 100, jobs: 1 };
        assert_eq!(
            ok.check().unwrap(),
            (vec!["open-0".to_string(), "corridor".to_string()], vec!["printed".to_string(), "grounded".to_string()])
        );
        assert_eq!(
            StudyRequest { kinds: None, models: None, ..ok.clone() }.check().unwrap(),
            (KINDS.iter().map(|k| k.0.to_string()).collect(), MODELS.iter().map(|k| k.to_string()).collect())
        );
        let e = StudyRequest { models: Some("printed,magic".into()), ..ok.clone() }.check().unwrap_err();
        assert!(e.contains("--models") && e.contains("`magic`") && e.contains("grounded"), "{e}");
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
        let rows = study(&["open-45".to_string()], &["printed".to_string(), "grounded".to_string()], 1, 120, 2).unwrap();
        assert_eq!(rows.len(), 4);
        let order: Vec<(&str, &str)> = rows.iter().map(|r| (r.model.as_str(), r.leader.as_str())).collect();
        assert_eq!(order, [("printed", "vector"), ("printed", "scalar"), ("grounded", "vector"), ("grounded", "scalar")]);
        for r in &rows {
            let a = r.arrival.expect("on an open map both leaders arrive");
            // at rho = 2 the leader needs at least straight / 2 steps, and flies no shorter than the line
            assert!(a as f64 >= r.straight / 2.0 - 1.0, "{r:?}");
            assert!(r.path >= r.straight - 6.0, "{r:?}");
            let share = r.followers_in.expect("measured after an arrival");
            assert!((0.0..=1.0).contains(&share), "{r:?}");
        }
    }

    /// Each model sets exactly its keys, and the printed one none (so its `scenario.toml`
    /// is the one of before the keys existed).
    #[test]
    fn models_set_their_keys() {
        let (s, _) = map("corridor", 2, 300).unwrap();
        let p = with_model(&s, "printed");
        assert_eq!((p.nav_model, p.nav_field, p.nav_sight, p.nav_follow), (None, None, None, None));
        assert!(!p.to_toml().contains("nav_model"));
        let f = with_model(&s, "field");
        assert_eq!((f.nav_field(), f.nav_sight(), f.nav_follow()), (NavField::Free, NavSight::Through, NavFollow::Leader));
        let l = with_model(&s, "sight");
        assert_eq!((l.nav_field(), l.nav_sight(), l.nav_follow()), (NavField::All, NavSight::Line, NavFollow::Leader));
        let w = with_model(&s, "follow");
        assert_eq!((w.nav_field(), w.nav_sight(), w.nav_follow()), (NavField::All, NavSight::Through, NavFollow::Field));
        let g = with_model(&s, "grounded");
        assert_eq!((g.nav_field(), g.nav_sight(), g.nav_follow()), (NavField::Free, NavSight::Line, NavFollow::Field));
        assert!(g.to_toml().contains("nav_model = \"grounded\""));
    }

    /// Under the grounded model no UAV ever stands in or passes through an obstacle cell,
    /// on the maps that trap (every step of a u-shape, pocket and corridor flight).
    #[test]
    fn grounded_uavs_never_enter_or_cross_an_obstacle() {
        use crate::runtime::world::World;
        for kind in ["u-shape", "pocket", "corridor"] {
            let (s, _) = map(kind, 3, 160).unwrap();
            let s = with_model(&s, "grounded");
            let mask = s.obstacle_mask();
            let map_rect = s.bounds();
            let blocked = |c: msgs::Cell| !map_rect.contains(c) || mask[map_rect.index(c)];
            let mut w = World::new(&s, &msgs::Tiling::single(s.width, s.height));
            let mut before: Vec<Option<msgs::DVec2>> = w.uavs().iter().map(|u| u.nav.map(|n| n.pos)).collect();
            for t in 1..=s.steps {
                w.step(t, false);
                for (k, u) in w.uavs().iter().enumerate() {
                    assert!(!blocked(u.cell), "{kind}: uav {k} in obstacle cell {:?} at step {t}", u.cell);
                    if let (Some(a), Some(b)) = (before[k], u.nav.map(|n| n.pos)) {
                        assert!(msgs::sight::segment_clear(a, b, &blocked), "{kind}: uav {k} crossed an obstacle at step {t}: {a} -> {b}");
                    }
                    before[k] = u.nav.map(|n| n.pos);
                }
            }
        }
    }
}

/// What `orchestrator nav-study` was asked for, checked by [`StudyRequest::check`].
#[derive(Debug, Clone)]
pub struct StudyRequest {
    /// Comma-separated map kinds; None: all of [`KINDS`].
    pub kinds: Option<String>,
    /// Comma-separated models; None: all of [`MODELS`].
    pub models: Option<String>,
    pub seeds: u64,
    pub steps: u32,
    pub jobs: usize,
}

impl StudyRequest {
    /// The kinds and models to run, or an error naming the bad option and value (exit 2).
    pub fn check(&self) -> Result<(Vec<String>, Vec<String>), String> {
        if self.seeds < 1 {
            return Err(format!("--seeds {}: must be at least 1", self.seeds));
        }
        if self.steps < 1 {
            return Err(format!("--steps {}: must be at least 1", self.steps));
        }
        let names: Vec<&str> = KINDS.iter().map(|k| k.0).collect();
        let kinds = pick("--kinds", "map kind", self.kinds.as_deref(), &names)?;
        let models = pick("--models", "model", self.models.as_deref(), &MODELS)?;
        Ok((kinds, models))
    }
}

/// The comma-separated `list` of option `option` (None: every one of `known`), or an error
/// naming the option, the bad entry and the known ones.
fn pick(option: &str, what: &str, list: Option<&str>, known: &[&str]) -> Result<Vec<String>, String> {
    let Some(list) = list else { return Ok(known.iter().map(|k| k.to_string()).collect()) };
    let picked: Vec<String> = list.split(',').map(|k| k.trim().to_string()).collect();
    match picked.iter().find(|k| !known.contains(&k.as_str())) {
        Some(bad) => Err(format!("{option}: {what} `{bad}` is not one of {}", known.join(", "))),
        None => Ok(picked),
    }
}

/// The study as text for the terminal: the summary table and the verdict.
pub fn render(rows: &[StudyRow]) -> String {
    use crate::analysis::nav_study as ns;
    let sums = ns::summarise(rows);
    let mut s = ns::table(&sums);
    for m in MODELS {
        let one = ns::of_model(&sums, m);
        if !one.is_empty() {
            s += &format!("\n{m}: {}\n", ns::verdict(&one, super::compare::PAPER_ARRIVAL));
        }
    }
    s += &format!("\n{}\n", ns::ingredients(&sums));
    s
}
