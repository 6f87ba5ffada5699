//! `orchestrator sweep`: its rows are the figures of the single runs it stands for.

use std::path::{Path, PathBuf};
use std::process::Command;

fn orchestrator() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orchestrator"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarm-sweep-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

/// The figures a sweep row must carry, from a run's summary.json, as the CSV prints them.
fn expected(s: &serde_json::Value) -> Vec<String> {
    let opt = |v: &serde_json::Value| if v.is_null() { String::new() } else { v.to_string() };
    vec![
        s["seed"].to_string(),
        opt(&s["first_all_found_step"]),
        s["coverage"].as_f64().unwrap().to_string(),
        s["revisit_response"]["mean"].as_f64().map(|m| m.to_string()).unwrap_or_default(),
        s["targets_found"].to_string(),
        s["targets"].to_string(),
        s["revisits"].to_string(),
    ]
}

#[test]
fn two_values_and_two_seeds_give_the_four_single_runs() {
    let d = tmp("grid");
    let sweep = d.join("sweep");
    // a short period, so that these short runs have revisits and a mean response
    let o = orchestrator()
        .args([
            "sweep",
            "--quiet",
            "--scenario",
            "paper-50",
            "--steps",
            "150",
            "--param",
            "period=40",
            "--param",
            "p_random=0.1,0.4",
            "--seeds",
            "2",
            "--jobs",
            "2",
            "--out",
        ])
        .arg(&sweep)
        .output()
        .unwrap();
    assert!(o.status.success(), "sweep failed: {}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(sweep.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "period,p_random,seed,first_all_found_step,final_coverage,mean_revisit_response,targets_found,targets,revisits,run"
    );
    assert_eq!(lines.len(), 5, "{csv}");
    let mut k = 1;
    let mut some_revisits = false;
    for p in ["0.1", "0.4"] {
        for seed in ["1", "2"] {
            let single = d.join(format!("single-{p}-{seed}"));
            let o = orchestrator()
                .args(["run", "--in-process", "--quiet", "--scenario", "paper-50", "--steps", "150", "--param", "period=40", "--param"])
                .arg(format!("p_random={p}"))
                .args(["--seed", seed, "--out"])
                .arg(&single)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let s = summary(&single);
            some_revisits |= s["revisits"].as_u64().unwrap() > 0;
            let row: Vec<&str> = lines[k].split(',').collect();
            assert_eq!(row[..2], ["40", p], "row {k}: {}", lines[k]);
            assert_eq!(row[2..9], expected(&s)[..], "row {k} differs from the single run p_random={p} seed {seed}");
            // the row's folder is that very run
            let folder = sweep.join(row[9]);
            assert_eq!(
                summary(&folder).as_object().unwrap().iter().filter(|(k, _)| *k != "runtime").collect::<Vec<_>>(),
                s.as_object().unwrap().iter().filter(|(k, _)| *k != "runtime").collect::<Vec<_>>()
            );
            for f in ["trajectories.csv", "events.jsonl", "metrics.csv", "plots/paths.png"] {
                assert!(std::fs::read(folder.join(f)).unwrap() == std::fs::read(single.join(f)).unwrap(), "{f} of {} differs", row[9]);
            }
            k += 1;
        }
    }
    assert!(some_revisits, "the test runs should have revisits, to check the mean response");
    let png = std::fs::read(sweep.join("sweep.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(sweep.join("sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("final coverage"), "sweep.svg");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bad_value_exits_2_and_writes_nothing() {
    let d = tmp("bad");
    let cases: [(&[&str], &[&str]); 5] = [
        (&["--param", "p_random=0.1,7"], &["p_random", "7"]),
        (&["--param", "bogus=1,2"], &["bogus"]),
        (&["--param", "p_random"], &["p_random", "key=value"]),
        (&["--param", "sd=3", "--seeds", "0"], &["--seeds 0"]),
        (&["--param", "sd=3", "--jobs", "0"], &["--jobs 0"]),
    ];
    for (bad, names) in cases {
        let o = orchestrator().args(["sweep", "--out"]).arg(&d).args(bad).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {err}");
        assert!(names.iter().all(|n| err.contains(n)), "{bad:?}: {err}");
        assert!(!d.exists(), "{bad:?} wrote {}", d.display());
    }
}
