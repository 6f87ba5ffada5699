//! The paper's experiments as one plan: `orchestrator paper-plan` prints it for
//! `launch-scripts/reproduce-paper.sh`, which runs it, and `orchestrator report` reads the
//! folders it names ([`crate::analysis::report`]). A folder renamed here is renamed for both.

/// The maps of Figs. 4-6.
pub const MAPS: [&str; 2] = ["paper-50", "paper-100"];
pub const STRATEGIES: [&str; 2] = ["pheromone", "exhaustive"];
pub const LEADERS: [&str; 2] = ["vector", "scalar"];
pub const NAV: &str = "nav-100";
pub const FIG7: &str = "fig7";
pub const ROBUSTNESS: &str = "robustness";
/// The folder of the navigation study under the report's folder.
pub const NAV_STUDY: &str = "nav-study";
/// The numbers of UAVs lost in the robustness runs (Section 4.3.3).
pub const LOSSES: [u32; 3] = [1, 2, 3];
/// In a planned run's arguments, `@fig7-steps:FOLDER`: the steps `orchestrator fig7-steps`
/// picks from the run in FOLDER, put in by the script once that run is done.
pub const FIG7_STEPS: &str = "@fig7-steps:";

/// The folder of the runs of `map` with `strategy`: `paper-50/pheromone`.
pub fn map_folder(map: &str, strategy: &str) -> String {
    format!("{map}/{strategy}")
}

/// The folder of the robustness runs: `robustness/pheromone-lose-2`.
pub fn loss_folder(strategy: &str, k: u32) -> String {
    format!("{ROBUSTNESS}/{strategy}-lose-{k}")
}

/// The folder of the navigation runs with `leader`: `nav-100/vector`.
pub fn nav_folder(leader: &str) -> String {
    format!("{NAV}/{leader}")
}

/// The run whose fields Fig. 7's steps are picked from.
pub fn fig7_source() -> String {
    format!("{}/seed-1", map_folder(MAPS[0], STRATEGIES[0]))
}

/// The knobs of `reproduce-paper.sh`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlanOptions {
    pub seeds: u32,
    pub steps_100: u32,
    pub lose_at: u32,
}

/// One run of the plan: a label for the log, its folder under the results folder, and the
/// options of `orchestrator run` besides `--out` (and the mode's own).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlannedRun {
    pub label: String,
    pub folder: String,
    pub args: Vec<String>,
}

fn run(label: String, folder: String, args: &[&str]) -> PlannedRun {
    PlannedRun { label, folder, args: args.iter().map(|a| a.to_string()).collect() }
}

/// Every run, in the order they are run (Fig. 7's after the run it picks its steps from).
/// The exhaustive baseline draws no random numbers: it runs once, seed 1.
pub fn plan(o: PlanOptions) -> Vec<PlannedRun> {
    let mut v = Vec::new();
    let steps_100 = o.steps_100.to_string();
    let lose_at = o.lose_at.to_string();
    for map in MAPS {
        let steps: &[&str] = if map == "paper-100" { &["--steps", &steps_100] } else { &[] };
        for s in 1..=o.seeds {
            let seed = s.to_string();
            let args = [&["--scenario", map, "--seed", &seed][..], steps].concat();
            v.push(run(format!("{map} pheromone seed {s}"), format!("{}/seed-{s}", map_folder(map, "pheromone")), &args));
        }
        let args = [&["--scenario", map, "--seed", "1"][..], steps, &["--strategy", "exhaustive"]].concat();
        v.push(run(format!("{map} exhaustive"), format!("{}/seed-1", map_folder(map, "exhaustive")), &args));
        if map == MAPS[0] {
            let steps = format!("{FIG7_STEPS}{}", fig7_source());
            let args = ["--scenario", map, "--seed", "1", "--dump-fields", &steps];
            v.push(run(format!("Fig. 7: {map} seed 1, fields dumped"), FIG7.into(), &args));
        }
    }
    for k in LOSSES {
        let ks = k.to_string();
        for s in 1..=o.seeds {
            let seed = s.to_string();
            let args = ["--scenario", MAPS[0], "--seed", &seed, "--lose-uavs", &ks, "--lose-at", &lose_at];
            v.push(run(
                format!("paper-50, {k} lost after step {lose_at}, seed {s}"),
                format!("{}/seed-{s}", loss_folder("pheromone", k)),
                &args,
            ));
        }
        let args = ["--scenario", MAPS[0], "--seed", "1", "--strategy", "exhaustive", "--lose-uavs", &ks, "--lose-at", &lose_at];
        v.push(run(
            format!("paper-50 exhaustive, {k} lost after step {lose_at}"),
            format!("{}/seed-1", loss_folder("exhaustive", k)),
            &args,
        ));
    }
    for s in 1..=o.seeds {
        let seed = s.to_string();
        for leader in LEADERS {
            let args = ["--scenario", NAV, "--seed", &seed, "--leader", leader];
            v.push(run(format!("{NAV} {leader} leader seed {s}"), format!("{}/seed-{s}", nav_folder(leader)), &args));
        }
    }
    v
}

/// The plan as the script reads it: one run a line, `LABEL<TAB>FOLDER<TAB>ARGS` (the
/// arguments separated by spaces; none holds one).
pub fn render(runs: &[PlannedRun]) -> String {
    runs.iter().map(|r| format!("{}\t{}\t{}\n", r.label, r.folder, r.args.join(" "))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plan_has_every_experiment_once() {
        let runs = plan(PlanOptions { seeds: 10, steps_100: 10000, lose_at: 50 });
        assert_eq!(runs.len(), 7 * 10 + 6, "what reproduce-paper.sh has always run");
        let mut folders: Vec<&str> = runs.iter().map(|r| r.folder.as_str()).collect();
        folders.sort_unstable();
        folders.dedup();
        assert_eq!(folders.len(), runs.len());
        let fig7 = runs.iter().position(|r| r.folder == FIG7).unwrap();
        assert!(runs.iter().position(|r| r.folder == fig7_source()).unwrap() < fig7);
        assert!(runs.iter().all(|r| r.args.iter().all(|a| !a.contains(' ') && !a.contains('\t'))));
        assert!(render(&runs).lines().all(|l| l.split('\t').count() == 3));
    }
}
