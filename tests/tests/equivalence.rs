//! The acceptance test of the multi-process system: for the same scenario and seed it
//! writes exactly the run folder of `orchestrator run --in-process`, whatever the tiling.

use crate::common::*;
use std::path::Path;
use std::time::Duration;

/// The options both runs of a comparison share.
fn run_args<'a>(scenario: &'a str, steps: &'a str, dumps: &'a str, out: &'a Path) -> [&'a str; 10] {
    ["--scenario", scenario, "--seed", "7", "--steps", steps, "--dump-fields", dumps, "--out", out.to_str().unwrap()]
}

/// A real-time run (`--sched fifo`) has the machine to itself: while it runs, the other runs of
/// this binary would get almost no CPU (a run can then take minutes), so they share this
/// lock and the real-time one takes it alone.
static REALTIME: std::sync::RwLock<()> = std::sync::RwLock::new(());

fn in_process(scenario: &str, steps: &str, dumps: &str, out: &Path) {
    let _shared = REALTIME.read().unwrap_or_else(|e| e.into_inner());
    let o = run_to_end(orchestrator(&[&["--in-process"][..], &run_args(scenario, steps, dumps, out)].concat()), Duration::from_secs(300));
    assert!(o.status.success(), "in-process run failed: {}", String::from_utf8_lossy(&o.stderr));
}

fn multi(test: &str, scenario: &str, tiles: &str, steps: &str, dumps: &str, out: &Path, extra: &[&str]) -> serde_json::Value {
    let (_shared, _alone) = match extra.contains(&"fifo") {
        true => (None, Some(REALTIME.write().unwrap_or_else(|e| e.into_inner()))),
        false => (Some(REALTIME.read().unwrap_or_else(|e| e.into_inner())), None),
    };
    let run = run_name(test);
    let own = ["--tiles", tiles, "--run-name", &run];
    let o = run_to_end(orchestrator(&[extra, &run_args(scenario, steps, dumps, out), &own].concat()), Duration::from_secs(300));
    assert!(o.status.success(), "multi-process run failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(leftover_shm(&run).is_empty(), "run {run} left iceoryx2 files: {:?}", leftover_shm(&run));
    let s = summary(out);
    assert_eq!(s["runtime"]["mode"], "multi-process");
    let agents: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("agents.json")).unwrap()).unwrap();
    for a in agents["agents"].as_array().unwrap() {
        let pid = a["pid"].as_u64().unwrap() as u32;
        assert!(!msgs::ipc::process_alive(pid) || is_zombie_free(pid), "agent {a} still alive after the run");
    }
    s
}

/// A pid may have been reused by an unrelated process; only our own agents matter.
fn is_zombie_free(pid: u32) -> bool {
    let exe = std::fs::read_link(format!("/proc/{pid}/exe")).ok();
    !exe.is_some_and(|e| e.ends_with("place-agent") || e.ends_with("uav-agent"))
}

fn check(test: &str, scenario: &str, tiles: &str, steps: &str, dumps: &str) {
    let d = tmp_dir(test);
    let (a, b) = (d.join("in"), d.join("multi"));
    in_process(scenario, steps, dumps, &a);
    let s = multi(test, scenario, tiles, steps, dumps, &b, &[]);
    let n = assert_same_run(&a, &b);
    assert!(n >= 6 + dumps.split(',').count(), "only {n} files compared");
    assert_eq!(s["runtime"]["dropped_messages"], 0);
    // Lost wake-ups a tick made up for: stuck listeners (none with the patched iceoryx2-cal,
    // docs/upstream-iceoryx2-event-race.md; msgs/tests/event_race.rs checks the drain order
    // itself), and ticks on which a tile found work no notification announced (about one per
    // 1,600 tile-steps at 8x8: a neighbour's wake-up that `progress::completes` held back; another
    // wake-up soon picks the work up). A crawl, whose steps only ticks move on, counts about
    // one a step; the bound is half that. No timing is checked.
    let healed = s["runtime"]["healed_wakeups"].as_u64().expect("healed_wakeups in runtime");
    let bound = 10 + steps.parse::<u64>().unwrap() / 2;
    assert!(healed <= bound, "{healed} lost wake-ups healed by ticks in one run (bound {bound}): {}", s["runtime"]);
    let wakeups = s["runtime"]["place_wakeups_per_step"].as_f64().expect("place_wakeups_per_step in runtime");
    assert!(wakeups > 0.0, "no place-agent wake-ups counted: {}", s["runtime"]);
    assert_sched(&s, "batch");
    let _ = std::fs::remove_dir_all(&d);
}

/// Every agent ran under `policy`, as the orchestrator read it from /proc at the run's end.
fn assert_sched(s: &serde_json::Value, policy: &str) {
    assert_eq!(s["runtime"]["sched"], policy);
    let agents = s["runtime"]["agents"].as_array().expect("agents in runtime");
    assert!(!agents.is_empty());
    for a in agents {
        assert_eq!(a["sched"], policy, "agent {a}");
    }
}

/// `--sched` reaches every agent (each sets it from its configuration) and changes nothing
/// in the run folder; where real-time is not allowed, the run refuses at once and says why.
/// The real-time run is short: while it runs, the tests running beside it get little CPU.
#[test]
fn the_scheduling_policy_reaches_every_agent_and_changes_nothing() {
    let d = tmp_dir("eqsched");
    let (a, b) = (d.join("in"), d.join("multi"));
    in_process("paper-50", "40", "1,40", &a);
    // a root CI machine may use real-time scheduling; a user account may not
    if msgs::ipc::may_use(msgs::Sched::Fifo) {
        let s = multi("eqsched", "paper-50", "2x2", "40", "1,40", &b, &["--sched", "fifo"]);
        assert_sched(&s, "fifo");
        assert!(assert_same_run(&a, &b) >= 6);
    } else {
        let run = run_name("eqsched");
        let o = run_to_end(
            orchestrator(&[
                "--sched",
                "fifo",
                "--scenario",
                "paper-50",
                "--steps",
                "20",
                "--tiles",
                "2x2",
                "--run-name",
                &run,
                "--out",
                b.to_str().unwrap(),
            ]),
            Duration::from_secs(60),
        );
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--sched fifo") && err.contains("ulimit -r"), "{err}");
        assert!(leftover_shm(&run).is_empty());
    }
    let o = run_to_end(orchestrator(&["--sched", "deadline", "--scenario", "paper-50"]), Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("deadline"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn paper_50_on_1x1_tiles() {
    check("eq11", "paper-50", "1x1", "200", "1,50,200");
}

#[test]
fn paper_50_on_2x2_tiles() {
    check("eq22", "paper-50", "2x2", "300", "1,50,185,300");
}

/// The scale case: 64 place agents and 100 UAVs (165 processes), a short run.
#[test]
fn swarm_200_on_8x8_tiles() {
    check("eq88", "swarm-200", "8x8", "60", "1,30,60");
}

#[test]
fn paper_50_on_3x2_tiles() {
    check("eq32", "paper-50", "3x2", "300", "1,120,300");
}

/// A 53x37 map cut 3x2 (tiles of 18/18/17 by 19/18 cells), the exhaustive baseline too.
#[test]
fn uneven_non_square_map() {
    let d = tmp_dir("uneven-scn");
    let scn = d.join("uneven.toml");
    std::fs::write(
        &scn,
        r#"base = "paper-50"
name = "uneven-53x37"
width = 53
height = 37
period = 60
targets = [[4, 30], [50, 33], [26, 18], [12, 6], [40, 9], [17, 19]]
obstacles = [{ x = 8, y = 22, w = 5, h = 6 }, { x = 30, y = 25, w = 9, h = 3 }, { x = 17, y = 8, w = 2, h = 8 }, { x = 35, y = 14, w = 4, h = 5 }]
uavs = [{ x = 10, y = 1, heading = "N" }, { x = 20, y = 1, heading = "N" }, { x = 30, y = 1, heading = "NE" }, { x = 45, y = 2, heading = "W" }, { x = 50, y = 35, heading = "S" }, { x = 2, y = 35, heading = "E" }]
"#,
    )
    .unwrap();
    let s = scn.to_str().unwrap();
    check("equneven", s, "3x2", "300", "1,77,300");
    let ex = d.join("exhaustive.toml");
    std::fs::write(
        &ex,
        std::fs::read_to_string(&scn)
            .unwrap()
            .replace("name = \"uneven-53x37\"", "name = \"uneven-exhaustive\"\nstrategy = \"exhaustive\""),
    )
    .unwrap();
    check("equnevenex", ex.to_str().unwrap(), "2x3", "150", "150");
    let _ = std::fs::remove_dir_all(&d);
}

/// The same scenario and seed give byte-identical run folders, run after run; another seed
/// does not.
#[test]
fn two_runs_with_one_seed_write_identical_files() {
    let d = tmp_dir("determinism");
    let run = |seed: &str, out: &Path| {
        let o = run_to_end(
            orchestrator(&["--in-process", "--seed", seed, "--steps", "400", "--dump-fields", "1,400", "--out", out.to_str().unwrap()]),
            Duration::from_secs(120),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run("3", &d.join("a"));
    run("3", &d.join("b"));
    run("4", &d.join("c"));
    assert!(assert_same_run(&d.join("a"), &d.join("b")) >= 8);
    let ta = std::fs::read(d.join("a/trajectories.csv")).unwrap();
    let tc = std::fs::read(d.join("c/trajectories.csv")).unwrap();
    assert_ne!(ta, tc, "another seed gave the same trajectories");
    let _ = std::fs::remove_dir_all(&d);
}

/// On a tiling of up to 16 tiles no port is opened once the clock runs (`Tiling::links_all`):
/// every UAV links every tile before it, and every tile opens a notifier to every UAV. Read
/// from the agents' own exit lines (`RUST_LOG`): a UAV's links opened are the tiles, and no
/// tile opened a notifier in the run. A paper-50 UAV crosses tiles within a few hundred
/// steps, so without the links made up front the tiles would open notifiers as they come.
#[test]
fn on_a_small_tiling_no_port_is_opened_in_the_run() {
    let d = tmp_dir("linksall");
    let run = run_name("linksall");
    let out = d.join("multi");
    let mut cmd =
        orchestrator(&["--scenario", "paper-50", "--tiles", "2x2", "--steps", "600", "--run-name", &run, "--out", out.to_str().unwrap()]);
    cmd.env("RUST_LOG", "warn,uav_agent=info,place_agent=info");
    let o = run_to_end(cmd, Duration::from_secs(300));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "run failed: {err}");
    let exits: Vec<&str> = err.lines().filter(|l| l.contains("exiting")).collect();
    let field = |l: &str, k: &str| -> Option<u64> {
        let i = l.find(&format!("{k}="))? + k.len() + 1;
        l[i..].split(|c: char| !c.is_ascii_digit()).next()?.parse().ok()
    };
    let uavs: Vec<u64> = exits.iter().filter_map(|l| field(l, "links_opened")).collect();
    let tiles: Vec<u64> = exits.iter().filter_map(|l| field(l, "notifiers_opened")).collect();
    let n_uavs = summary(&out)["uavs"].as_u64().expect("the UAVs in summary.json") as usize;
    assert_eq!(tiles.len(), 4, "four place agents' exit lines:\n{err}");
    assert_eq!(uavs.len(), n_uavs, "every UAV's exit line:\n{err}");
    assert!(uavs.iter().all(|&n| n == 4), "a UAV opened other links than the four tiles': {uavs:?}");
    assert!(tiles.iter().all(|&n| n == 0), "a tile opened notifiers in the run: {tiles:?}");
    assert!(leftover_shm(&run).is_empty(), "run {run} left iceoryx2 files: {:?}", leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}
