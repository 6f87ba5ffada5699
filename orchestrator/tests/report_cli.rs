//! `orchestrator report`: the numbers of REPORT.md are those of the runs' summary.json.

use std::path::{Path, PathBuf};
use std::process::Command;

fn orchestrator() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orchestrator"))
}

fn run(args: &[&str], out: &Path) {
    let o = orchestrator().args(["run", "--in-process", "--quiet"]).args(args).arg("--out").arg(out).output().unwrap();
    assert!(o.status.success(), "run {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

/// Median, smallest and largest, computed here independently of the report's code.
fn mmm(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let med = if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 };
    (med, v[0], v[n - 1])
}

/// The cells of the table row of REPORT.md whose first cells are `start`.
fn row<'a>(md: &'a str, start: &[&str]) -> Vec<&'a str> {
    md.lines()
        .filter(|l| l.starts_with('|'))
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect::<Vec<_>>())
        .find(|cells| cells.len() >= start.len() && cells.iter().zip(start).all(|(c, s)| c.starts_with(s)))
        .unwrap_or_else(|| panic!("no table row starting {start:?} in\n{md}"))
}

fn values(dirs: &[PathBuf], f: impl Fn(&serde_json::Value) -> Option<f64>) -> Vec<f64> {
    dirs.iter().filter_map(|d| f(&summary(d))).collect()
}

/// The runs a report is made from, under `root`: three paper-50 seeds, one exhaustive, two
/// and one with UAVs lost, two navigation seeds per leader, and the Fig. 7 run.
struct Runs {
    pher: Vec<PathBuf>,
    exh: PathBuf,
    lost: Vec<PathBuf>,
    lost_x: PathBuf,
    nav: Vec<Vec<PathBuf>>,
    /// The step seed 1 finds every target, where Fig. 7 shows it.
    all_found: u64,
}

fn make_runs(root: &Path) -> Runs {
    // short paper-50 runs with a short revisit period, so that they have revisits
    let short = ["--scenario", "paper-50", "--steps", "300", "--param", "period=60"];
    let pher: Vec<PathBuf> = (1..=3).map(|s| root.join(format!("paper-50/pheromone/seed-{s}"))).collect();
    for (s, d) in pher.iter().enumerate() {
        run(&[&short[..], &["--seed", &(s + 1).to_string()]].concat(), d);
    }
    let exh = root.join("paper-50/exhaustive/seed-1");
    run(&[&short[..], &["--strategy", "exhaustive"]].concat(), &exh);
    let lost: Vec<PathBuf> = (1..=2).map(|s| root.join(format!("robustness/pheromone-lose-2/seed-{s}"))).collect();
    for (s, d) in lost.iter().enumerate() {
        run(&[&short[..], &["--seed", &(s + 1).to_string(), "--lose-uavs", "2", "--lose-at", "20"]].concat(), d);
    }
    let lost_x = root.join("robustness/exhaustive-lose-2/seed-1");
    run(&[&short[..], &["--strategy", "exhaustive", "--lose-uavs", "2", "--lose-at", "20"]].concat(), &lost_x);
    let mut nav = Vec::new();
    for leader in ["vector", "scalar"] {
        let dirs: Vec<PathBuf> = (1..=2).map(|s| root.join(format!("nav-100/{leader}/seed-{s}"))).collect();
        for (s, d) in dirs.iter().enumerate() {
            run(&["--scenario", "nav-100", "--steps", "80", "--leader", leader, "--seed", &(s + 1).to_string()], d);
        }
        nav.push(dirs);
    }
    let o = orchestrator().arg("fig7-steps").arg(&pher[0]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dumps = String::from_utf8(o.stdout).unwrap().trim().to_string();
    let all_found = summary(&pher[0])["first_all_found_step"].as_u64().expect("seed 1 finds all targets in 300 steps");
    assert!(dumps.starts_with(&format!("{all_found},")), "fig7-steps printed {dumps}");
    run(&[&short[..], &["--seed", "1", "--dump-fields", &dumps]].concat(), &root.join("fig7"));

    Runs { pher, exh, lost, lost_x, nav, all_found }
}

/// Every figure is in `figures/` as PNG and SVG, and REPORT.md shows the SVG and links the PNG.
fn assert_figures_shown(root: &Path, md: &str) {
    for f in ["fig4_paper-50", "fig5_paper-50", "fig6_paper-50", "fig7", "fig9", "fig10", "robustness"] {
        let b = std::fs::read(root.join("figures").join(format!("{f}.png"))).unwrap_or_else(|_| panic!("no figures/{f}.png"));
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        let svg = std::fs::read_to_string(root.join("figures").join(format!("{f}.svg"))).unwrap_or_else(|_| panic!("no figures/{f}.svg"));
        assert!(svg.starts_with("<svg") && svg.contains("<text"), "figures/{f}.svg");
        assert!(md.contains(&format!("](figures/{f}.svg)")), "REPORT.md does not show {f}.svg");
        assert!(md.contains(&format!("](figures/{f}.png)")), "REPORT.md does not link {f}.png");
    }
}

#[test]
fn the_report_shows_the_numbers_of_the_runs() {
    let root = std::env::temp_dir().join(format!("swarm-report-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let Runs { pher, exh, lost, lost_x, nav, all_found } = make_runs(&root);
    let o = orchestrator().arg("report").arg(&root).output().unwrap();
    assert!(o.status.success(), "report failed: {}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(root.join("REPORT.md")).unwrap();

    // Fig. 4: the first-all-found steps
    let all = values(&pher, |s| s["first_all_found_step"].as_f64());
    let (med, lo, hi) = mmm(all.clone());
    let r = row(&md, &["paper-50 ("]);
    assert_eq!(r[1..5], ["3", &med.to_string(), &format!("{lo}–{hi}"), &(3 - all.len()).to_string()], "Fig. 4 row {r:?}");
    let claim = row(&md, &["all 5 targets"]);
    assert!(claim[2].starts_with(&format!("step {med} (range {lo}–{hi};")), "{claim:?}");

    // Fig. 5: every revisit response of the three runs
    let responses: Vec<f64> = pher
        .iter()
        .flat_map(|d| summary(d)["revisit_response"]["all"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>())
        .collect();
    assert!(!responses.is_empty(), "the test runs should have revisits");
    let (med, lo, hi) = mmm(responses.clone());
    let n = responses.len() as f64;
    let share = |f: &dyn Fn(f64) -> bool| format!("{:.0} %", 100.0 * responses.iter().filter(|&&x| f(x)).count() as f64 / n);
    let r = row(&md, &["paper-50 (", "3", &responses.len().to_string()]);
    assert_eq!(
        r[3..8],
        [med.to_string(), format!("{lo}–{hi}"), share(&|x| x < 20.0), share(&|x| (20.0..=80.0).contains(&x)), share(&|x| x > 80.0)],
        "Fig. 5 row {r:?}"
    );

    // Fig. 6: final coverage of both strategies
    let (med, lo, hi) = mmm(values(&pher, |s| s["coverage"].as_f64()));
    let r = row(&md, &["paper-50", "pheromone", "3"]);
    assert_eq!(r[4..6], [format!("{med:.3}"), format!("{lo:.3}–{hi:.3}")], "Fig. 6 row {r:?}");
    let c = summary(&exh)["coverage"].as_f64().unwrap();
    let r = row(&md, &["paper-50", "exhaustive", "1"]);
    assert_eq!(r[4..6], [format!("{c:.3}"), format!("{c:.3}–{c:.3}")], "Fig. 6 row {r:?}");

    // robustness: coverage and targets found with 2 UAVs lost, and the intact runs as 0
    for (k, strategy, dirs) in
        [("2", "pheromone", lost.clone()), ("2", "exhaustive", vec![lost_x.clone()]), ("0", "pheromone", pher.clone())]
    {
        let (cm, cl, ch) = mmm(values(&dirs, |s| s["coverage"].as_f64()));
        let (fm, fl, fh) = mmm(values(&dirs, |s| s["targets_found"].as_f64()));
        let r = row(&md, &[k, strategy]);
        assert_eq!(
            r[2..7],
            [dirs.len().to_string(), format!("{cm:.3}"), format!("{cl:.3}–{ch:.3}"), fm.to_string(), format!("{fl}–{fh}")],
            "robustness row {r:?}"
        );
    }
    for d in &lost {
        assert_eq!(summary(d)["lost"]["uavs"].as_array().unwrap().len(), 2);
    }

    // Figs. 9, 10: leader arrival
    for (leader, dirs) in ["vector", "scalar"].iter().zip(&nav) {
        let arr = values(dirs, |s| s["leader_arrival_step"].as_f64());
        let r = row(&md, &[leader]);
        assert_eq!(r[1..3], ["2".to_string(), format!("{} of 2", arr.len())], "{r:?}");
        if !arr.is_empty() {
            let (med, lo, hi) = mmm(arr);
            assert_eq!(r[3..5], [med.to_string(), format!("{lo}–{hi}")], "navigation row {r:?}");
        }
    }

    // Fig. 7 at the all-found step; experiments not run say so
    assert!(row(&md, &["(a), (b)"])[1] == format!("step {all_found}"));
    assert!(md.contains("**Not run**: no `paper-100/pheromone/` runs."), "{md}");
    assert!(md.contains("**Not run**: no `nav-study/study.csv`"), "{md}");
    assert_figures_shown(&root, &md);

    // a run in the wrong folder is bad input: exit 2, naming it
    let wrong = root.join("paper-50/pheromone/seed-9");
    std::fs::create_dir_all(&wrong).unwrap();
    for f in ["summary.json", "metrics.csv", "scenario.toml", "complete.json"] {
        std::fs::copy(exh.join(f), wrong.join(f)).unwrap();
    }
    let o = orchestrator().arg("report").arg(&root).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("seed-9") && err.contains("exhaustive"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn report_of_a_missing_or_empty_folder_exits_2() {
    let o = orchestrator().args(["report", "/nonexistent/results"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/results"));
    let d = std::env::temp_dir().join(format!("swarm-report-empty-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let o = orchestrator().arg("report").arg(&d).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no experiment folders"));
    let _ = std::fs::remove_dir_all(&d);
}
