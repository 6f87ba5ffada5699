//! `orchestrator nav-compare`: the leader's arrival step with vector and with scalar
//! pheromones over many seeds (the comparison of Fig. 10), from in-process runs that stop
//! when the leader arrives (or after Nc steps).

use crate::runtime::world::World;
use msgs::scenario::LeaderMode;
use msgs::{Event, Scenario, Tiling};

pub use crate::analysis::report::PAPER_ARRIVAL;

/// The step at which the leader of `s` reaches the centre of the target region, if it does
/// within `s.steps`.
pub fn leader_arrival(s: &Scenario) -> Option<u32> {
    leader_flight(s, false).arrival
}

pub use crate::analysis::nav_study::FOLLOW_UP;

/// A leader's flight: when it arrived (None: trapped, no arrival within `s.steps`), the
/// length of its path until then (or until the last step) and the straight line from its
/// start to the region's centre, in cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flight {
    pub arrival: Option<u32>,
    pub path: f64,
    pub straight: f64,
    /// The share of followers whose cell is in the target region [`FOLLOW_UP`] steps after
    /// the leader's arrival (None: not measured, or no arrival).
    pub followers_in: Option<f64>,
}

/// Run `s` in-process until its leader arrives (or for `s.steps` steps); with `follow_up`,
/// [`FOLLOW_UP`] steps more to see where the followers are.
pub fn leader_flight(s: &Scenario, follow_up: bool) -> Flight {
    let mut w = World::new(s, &Tiling::single(s.width, s.height));
    let pos = |w: &World| w.uavs()[0].nav.map(|n| n.pos);
    let start = s.uavs.first().map_or((0.0, 0.0), |u| (u.x as f64, u.y as f64));
    let c = s.region_centre();
    let straight = ((c.x as f64 - start.0).powi(2) + (c.y as f64 - start.1).powi(2)).sqrt();
    let mut last = pos(&w);
    let mut path = 0.0;
    for t in 1..=s.steps {
        let arrived = w.step(t, false).iter().any(|r| r.events.iter().any(|e| matches!(e, Event::LeaderArrived { .. })));
        let now = pos(&w);
        if let (Some(a), Some(b)) = (last, now) {
            path += (b - a).length();
        }
        last = now.or(last);
        if arrived {
            let followers_in = follow_up.then(|| {
                for u in t + 1..=t + FOLLOW_UP {
                    w.step(u, false);
                }
                let region = s.region();
                let followers = &w.uavs()[1..];
                followers.iter().filter(|u| region.contains(u.cell)).count() as f64 / followers.len().max(1) as f64
            });
            return Flight { arrival: Some(t), path, straight, followers_in };
        }
    }
    Flight { arrival: None, path, straight, followers_in: None }
}

/// `f` over `items` on up to `jobs` threads, results in the order of `items`.
pub fn parallel<T: Sync, R: Send>(items: &[T], jobs: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let size = items.len().div_ceil(jobs.max(1)).max(1);
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = items.chunks(size).map(|chunk| scope.spawn(move || chunk.iter().map(f).collect::<Vec<R>>())).collect();
        handles.into_iter().flat_map(|h| h.join().expect("a comparison thread panicked")).collect()
    })
}

/// One seed's arrival steps: (seed, vector, scalar).
pub type Row = (u64, Option<u32>, Option<u32>);

/// Arrival steps for seeds `first..first+n`, both modes, in parallel over `jobs` threads.
pub fn compare(base: &Scenario, first: u64, n: u64, jobs: usize) -> Vec<Row> {
    let seeds: Vec<u64> = (first..first + n).collect();
    parallel(&seeds, jobs, |&seed| {
        let mut s = base.clone();
        s.seed = seed;
        s.leader = LeaderMode::Vector;
        let v = leader_arrival(&s);
        s.leader = LeaderMode::Scalar;
        (seed, v, leader_arrival(&s))
    })
}

/// The comparison as a table, with the parameters that matter and a verdict.
pub fn render(base: &Scenario, rows: &[Row]) -> String {
    use std::fmt::Write;
    let show = |a: Option<u32>| a.map_or("never".to_string(), |v| v.to_string());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "leader arrival at the region centre, {} ({}x{}, region {}x{} at ({}, {}), {} random obstacle areas), Nc = {}",
        base.name, base.width, base.height, base.region_w, base.region_h, base.region_x, base.region_y, base.random_obstacles, base.steps
    );
    let _ = writeln!(
        out,
        "sensorLD = {}, rho = {}, lambda = {} / {} / {}, guiding field E = {}, G = {}, d = {}, warm-up {} steps",
        base.sensor_ld, base.rho, base.lambda_ta, base.lambda_th, base.lambda_tr, base.nav_e, base.nav_g, base.nav_d, base.nav_warmup
    );
    let _ = writeln!(out, "{:>6} {:>8} {:>8}  first", "seed", "vector", "scalar");
    let (mut vs, mut ss) = (Vec::new(), Vec::new());
    let (mut vwins, mut swins, mut ties) = (0, 0, 0);
    for &(seed, v, s) in rows {
        let first = match (v, s) {
            (Some(a), Some(b)) if a < b => "vector",
            (Some(a), Some(b)) if a > b => "scalar",
            (Some(_), None) => "vector",
            (None, Some(_)) => "scalar",
            _ => "tie",
        };
        match first {
            "vector" => vwins += 1,
            "scalar" => swins += 1,
            _ => ties += 1,
        }
        vs.extend(v);
        ss.extend(s);
        let _ = writeln!(out, "{seed:>6} {:>8} {:>8}  {first}", show(v), show(s));
    }
    let med = |v: &mut Vec<u32>| crate::stats::median_u32(v).map_or("-".to_string(), |m| format!("{m}"));
    let range = |v: &[u32]| match (v.iter().min(), v.iter().max()) {
        (Some(a), Some(b)) => format!("{a}-{b}"),
        _ => "-".into(),
    };
    let (vr, sr) = (range(&vs), range(&ss));
    let _ = writeln!(
        out,
        "median {:>8} {:>8}  (range vector {vr}, scalar {sr}; arrived {}/{} and {}/{})",
        med(&mut vs),
        med(&mut ss),
        vs.len(),
        rows.len(),
        ss.len(),
        rows.len()
    );
    let _ = writeln!(out, "paper  {:>8} {:>8}  (one run, Fig. 10)", PAPER_ARRIVAL.0, PAPER_ARRIVAL.1);
    let _ = writeln!(out, "vector first on {vwins} seeds, scalar first on {swins}, ties {ties}");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrival_is_reported_and_matches_the_run_folder_event() {
        let mut s = msgs::scenario::nav_100();
        s.steps = 150;
        let a = leader_arrival(&s).expect("the leader of nav-100 seed 1 arrives within 150 steps");
        // the same run, recorded: the event is at the same step
        let dir = std::env::temp_dir().join(format!("swarm-compare-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let opts = crate::runtime::config::RawRunOptions {
            scenario: "nav-100".into(),
            steps: Some(150),
            out: Some(dir.clone()),
            in_process: true,
            quiet: true,
            ..Default::default()
        }
        .check()
        .unwrap();
        let summary = crate::run(&opts).unwrap();
        assert_eq!(summary.leader_arrival(), Some(a));
        let _ = std::fs::remove_dir_all(&dir);
        let rows = vec![(1, Some(a), Some(a + 5)), (2, None, Some(9))];
        let text = render(&s, &rows);
        assert!(text.contains("vector first on 1 seeds, scalar first on 1"), "{text}");
    }
}
