//! Issue 11, item 5: huge values are refused before anything is written or allocated, with
//! exit 2 and an error naming the key and the value; none panics (exit 101), hangs or eats
//! the machine's memory. Each case is a reproduction from the issue or its neighbour.

use crate::common::*;
use std::time::Duration;

fn stderr_of(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `orchestrator run ARGS --out OUT` in both modes: exit 2, the error names every word of
/// `names`, and `OUT` is never created.
fn refused(d: &std::path::Path, args: &[&str], names: &[&str]) {
    for mode in [&["--in-process"][..], &[][..]] {
        let out = d.join("out");
        let mut a = args.to_vec();
        a.extend_from_slice(mode);
        a.extend(["--out", out.to_str().unwrap()]);
        let o = run_to_end(orchestrator(&a), Duration::from_secs(60));
        let e = stderr_of(&o);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {e}");
        for n in names {
            assert!(e.contains(n), "the error for {a:?} does not name {n}: {e}");
        }
        assert!(!out.exists(), "{a:?} wrote {}", out.display());
    }
}

fn scenario_file(d: &std::path::Path, name: &str, lines: &str) -> String {
    let f = d.join(format!("{name}.toml"));
    std::fs::write(&f, format!("base = \"paper-50\"\n{lines}")).unwrap();
    f.to_str().unwrap().to_string()
}

#[test]
fn a_huge_sensor_radius_is_refused() {
    let d = tmp_dir("huge-sd");
    let f = scenario_file(&d, "sd", "sd = 2147483647\n");
    refused(&d, &["--scenario", &f], &["sd", "2147483647"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_huge_path_range_is_refused() {
    let d = tmp_dir("huge-d0");
    refused(&d, &["--param", "d0=1000000000"], &["d0", "1000000000"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_seed_toml_cannot_hold_is_refused_with_or_without_overrides() {
    let d = tmp_dir("huge-seed");
    refused(&d, &["--seed", "18446744073709551615"], &["seed", "18446744073709551615"]);
    refused(&d, &["--seed", "18446744073709551615", "--param", "p_random=0.1"], &["seed", "18446744073709551615"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_largest_seed_round_trips_through_the_run_folder() {
    let d = tmp_dir("max-seed");
    let out = d.join("out");
    let o = run_to_end(
        orchestrator(&["--in-process", "--steps", "3", "--seed", "9223372036854775807", "--out", out.to_str().unwrap()]),
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", stderr_of(&o));
    let back = msgs::Scenario::load(out.join("scenario.toml").to_str().unwrap()).unwrap();
    assert_eq!(back.seed, i64::MAX as u64);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_huge_map_is_refused_before_world_json() {
    let d = tmp_dir("huge-map");
    let f = scenario_file(&d, "map", "width = 100000\nheight = 100000\n");
    refused(&d, &["--scenario", &f], &["width", "100000"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn huge_counts_and_rectangles_are_refused() {
    let d = tmp_dir("huge-rect");
    let f = scenario_file(&d, "rect", "obstacles = [{ x = 1, y = 1, w = 2147483647, h = 1 }]\n");
    refused(&d, &["--scenario", &f], &["obstacles[0]", "2147483647"]);
    refused(&d, &["--steps", "4294967295"], &["steps", "4294967295"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_run_above_the_memory_limit_is_refused_and_the_limit_can_be_raised() {
    let d = tmp_dir("huge-memory");
    // a map the ranges allow, but whose run needs far more than 8 GiB
    let f = scenario_file(&d, "big", "width = 10000\nheight = 10000\n");
    refused(&d, &["--scenario", &f, "--max-memory-mib", "8192"], &["--max-memory-mib 8192", "MiB"]);
    refused(&d, &["--max-memory-mib", "1"], &["--max-memory-mib 1"]);
    let out = d.join("fits");
    let o = run_to_end(
        orchestrator(&["--in-process", "--steps", "2", "--max-memory-mib", "4096", "--out", out.to_str().unwrap()]),
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", stderr_of(&o));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_path_range_beyond_the_map_is_the_whole_map() {
    // d0 = 1e4 took 11.5 s for 3 steps; every cell of paper-50 lies within 71 cells of any
    // other, so d0 = 1e4 and d0 = 100 are the same model and must write the same folder.
    let d = tmp_dir("wide-d0");
    let (a, b) = (d.join("a"), d.join("b"));
    for (out, d0) in [(&a, "d0=10000"), (&b, "d0=100")] {
        let o = run_to_end(
            orchestrator(&["--in-process", "--steps", "20", "--param", d0, "--out", out.to_str().unwrap()]),
            Duration::from_secs(120),
        );
        assert!(o.status.success(), "{d0}: {}", stderr_of(&o));
    }
    let ta = std::fs::read(a.join("trajectories.csv")).unwrap();
    assert_eq!(ta, std::fs::read(b.join("trajectories.csv")).unwrap());
    let _ = std::fs::remove_dir_all(&d);
}
