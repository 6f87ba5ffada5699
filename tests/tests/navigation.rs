//! Navigation (Section 5) on the multi-process system: the whole mission of `nav-100`
//! (leader, followers, then detection in the target region) writes exactly the run folder of
//! the in-process run, also when agents are killed and restarted; planned UAV losses are
//! deterministic; followers never end a step in an obstacle.

use crate::common::*;
use std::collections::HashSet;
use std::path::Path;
use std::time::Duration;

fn run_ok(args: &[&str]) -> serde_json::Value {
    let o = run_to_end(orchestrator(args), Duration::from_secs(300));
    assert!(o.status.success(), "run {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    let out = args.iter().position(|a| *a == "--out").map(|i| args[i + 1]).expect("--out");
    summary(Path::new(out))
}

fn both(test: &str, common_args: &[&str], tiles: &str, extra_multi: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let d = tmp_dir(test);
    let (a, b) = (d.join("in"), d.join("multi"));
    let mut ia: Vec<&str> = common_args.to_vec();
    ia.extend(["--in-process", "--out", a.to_str().unwrap()]);
    let sa = run_ok(&ia);
    let run = run_name(test);
    let mut ib: Vec<&str> = common_args.to_vec();
    ib.extend(["--tiles", tiles, "--run-name", &run, "--out", b.to_str().unwrap()]);
    ib.extend(extra_multi);
    let sb = run_ok(&ib);
    assert!(leftover_shm(&run).is_empty(), "run {run} left iceoryx2 files: {:?}", leftover_shm(&run));
    let n = assert_same_run(&a, &b);
    assert!(n >= 6, "only {n} files compared");
    let _ = std::fs::remove_dir_all(&d);
    (sa, sb)
}

#[test]
fn nav_100_multi_process_equals_in_process() {
    let (s, _) = both("nav22", &["--scenario", "nav-100", "--seed", "3", "--steps", "200", "--dump-fields", "1,40,200"], "2x2", &[]);
    let arrival = s["leader_arrival_step"].as_u64().expect("the leader arrives");
    assert!(arrival < 200, "{s}");
    assert_eq!(s["leader"], "vector");
    assert!(s["targets_found"].as_u64().unwrap() >= 1, "detection after the arrival found nothing: {s}");
}

#[test]
fn nav_100_scalar_leader_on_uneven_3x2_tiles() {
    let (s, _) =
        both("nav32", &["--scenario", "nav-100", "--seed", "4", "--leader", "scalar", "--steps", "120", "--dump-fields", "60"], "3x2", &[]);
    assert_eq!(s["leader"], "scalar");
}

/// The grounded reading (`nav_model = grounded`: the guiding field among free cells only,
/// sensors in line of sight, followers that climb the field past a wall) on uneven tiles,
/// with agents killed: the place agents hold the free-cell field across tile borders and
/// the folder, `fields-nav/` included, is that of the in-process run.
#[test]
fn grounded_nav_100_multi_process_equals_in_process_with_kills() {
    let (s, sb) = both(
        "navgr",
        &["--scenario", "nav-100", "--seed", "3", "--steps", "160", "--param", "nav_model=grounded", "--dump-fields", "1,80,160"],
        "3x2",
        &["--chaos-every", "40", "--chaos-seed", "2"],
    );
    assert!(s["leader_arrival_step"].as_u64().is_some_and(|a| a < 160), "{s}");
    assert!(sb["runtime"]["chaos_kills"].as_u64().unwrap_or(0) >= 2, "{}", sb["runtime"]);
}

/// Random place agents and UAVs (the leader included) are killed during the navigation; the
/// replacements resume and the folder is still that of the in-process run.
#[test]
fn nav_100_survives_killed_agents() {
    let (_, sb) = both(
        "navchaos",
        &["--scenario", "nav-100", "--seed", "2", "--steps", "300", "--dump-fields", "30,300"],
        "2x2",
        &["--chaos-every", "25", "--chaos-seed", "5"],
    );
    let kills = sb["runtime"]["chaos_kills"].as_u64().unwrap_or(0);
    assert!(kills >= 5, "only {kills} kills: {}", sb["runtime"]);
}

/// `--lose-uavs K --lose-at T`: the last K UAVs stop after step T, in-process and
/// multi-process alike.
#[test]
fn planned_uav_losses_are_deterministic() {
    let d = tmp_dir("lose");
    let (s, _) =
        both("lose", &["--scenario", "paper-50", "--seed", "2", "--steps", "400", "--lose-uavs", "2", "--lose-at", "150"], "2x2", &[]);
    assert_eq!(s["lost"]["after_step"], 150);
    assert_eq!(s["lost"]["uavs"], serde_json::json!([6, 7]));
    let out = d.join("check");
    run_ok(&["--in-process", "--seed", "2", "--steps", "400", "--lose-uavs", "2", "--lose-at", "150", "--out", out.to_str().unwrap()]);
    let traj = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let mut last: [u32; 8] = [0; 8];
    for l in traj.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        last[f[1].parse::<usize>().unwrap()] = f[0].parse().unwrap();
    }
    assert_eq!(&last[6..], &[150, 150], "{last:?}");
    assert!(last[..6].iter().all(|&t| t == 400), "{last:?}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Over several seeds (obstacle layouts), no leader or follower position lies in an
/// obstacle cell, and no straight move between two recorded positions crosses one.
#[test]
fn navigating_uavs_never_enter_or_cross_obstacles() {
    let d = tmp_dir("navobst");
    for seed in 1..=4 {
        let out = d.join(format!("s{seed}"));
        let seed_s = seed.to_string();
        run_ok(&["--in-process", "--scenario", "nav-100", "--seed", &seed_s, "--steps", "120", "--out", out.to_str().unwrap()]);
        let world: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("world.json")).unwrap()).unwrap();
        let obstacles: HashSet<(i64, i64)> =
            world["obstacles"].as_array().unwrap().iter().map(|c| (c[0].as_i64().unwrap(), c[1].as_i64().unwrap())).collect();
        assert!(obstacles.len() > 100, "seed {seed}: too few obstacle cells to mean anything");
        let cell = |x: f64, y: f64| ((x + 0.5).floor() as i64, (y + 0.5).floor() as i64);
        let traj = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
        let mut prev: Vec<Option<(f64, f64)>> = vec![None; 16];
        let mut nav_rows = 0;
        for l in traj.lines().skip(1) {
            let f: Vec<&str> = l.split(',').collect();
            let (k, x, y, mode) = (f[1].parse::<usize>().unwrap(), f[2].parse::<f64>().unwrap(), f[3].parse::<f64>().unwrap(), f[5]);
            assert!(!obstacles.contains(&cell(x, y)), "seed {seed}: {l} ends in an obstacle");
            if mode == "leader" || mode == "follower" {
                nav_rows += 1;
                if let Some((px, py)) = prev[k] {
                    for i in 0..=64 {
                        let s = i as f64 / 64.0;
                        let c = cell(px + (x - px) * s, py + (y - py) * s);
                        assert!(!obstacles.contains(&c), "seed {seed}: {l} crosses obstacle cell {c:?}");
                    }
                }
            }
            prev[k] = Some((x, y));
        }
        assert!(nav_rows > 100, "seed {seed}: only {nav_rows} navigation rows");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_navigation_options_exit_2_and_write_nothing() {
    let d = tmp_dir("navbad");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["--scenario", "nav-100", "--leader", "sideways"], "sideways"),
        (&["--scenario", "paper-50", "--leader", "scalar"], "does not navigate"),
        (&["--scenario", "paper-50", "--lose-uavs", "8", "--lose-at", "10"], "--lose-uavs 8"),
        (&["--scenario", "paper-50", "--lose-uavs", "2", "--lose-at", "0"], "--lose-at 0"),
        (&["--scenario", "nav-100", "--param", "v_max=9"], "v_max"),
    ];
    for (args, needle) in cases {
        let mut a: Vec<&str> = args.to_vec();
        a.extend(["--in-process", "--out", o]);
        let r = run_to_end(orchestrator(&a), Duration::from_secs(30));
        let e = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "error for {args:?} does not name {needle}: {e}");
        assert!(!out.exists(), "a run folder was written for {args:?}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The leader killed for good (`--no-respawn`): no beacon comes any more, and the followers,
/// told the leader is lost, stop following and detect; the run ends normally.
#[test]
fn followers_carry_on_when_the_leader_is_lost_for_good() {
    let d = tmp_dir("navleaderlost");
    let out = d.join("multi");
    let run = run_name("navleaderlost");
    // a slow leader (rho 0.5), so that it is still leading when it is killed
    let mut g = start_run(&run, &["--scenario", "nav-100", "--param", "rho=0.5", "--tiles", "2x2", "--no-respawn"], &out);
    let pid = agent_pid(&out, "id", 0.into()).expect("the leader's pid");
    let exe = std::fs::read_link(format!("/proc/{pid}/exe")).ok();
    assert!(exe.is_some_and(|e| e.ends_with("uav-agent")), "pid {pid} is not our leader");
    // SAFETY: the pid of the leader our own orchestrator child started, checked just above.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let st = wait_run(&mut g, &out, Duration::from_secs(120), "after the leader was lost");
    assert!(st.success(), "the run failed after the leader was lost");
    let lost: Vec<serde_json::Value> = fault_events(&out).into_iter().filter(|e| e["event"] == "agent_lost").collect();
    assert!(lost.iter().any(|e| e["agent"] == "uav 0"), "{lost:?}");
    let s = summary(&out);
    assert!(s["leader_arrival_step"].is_null(), "the killed leader arrived: {s}");
    // every follower ends detecting, none is still following
    let traj = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let mut last_mode: std::collections::BTreeMap<String, String> = Default::default();
    for l in traj.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        last_mode.insert(f[1].to_string(), f[5].to_string());
    }
    for k in 1..=8 {
        let m = &last_mode[&k.to_string()];
        assert!(m != "follower" && m != "start", "follower {k} ends in mode {m}");
    }
    drop(g);
    assert!(leftover_shm(&run).is_empty(), "{:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}
