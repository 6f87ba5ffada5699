//! The text and figures of `REPORT.md`, section by section, from [`Experiments`]. Pure: the
//! figures come back as canvases with their file names.

mod common;
mod fig7;
mod navigation;
mod robustness;
mod search;

use crate::analysis::report::stats::{self, spread};
use crate::analysis::report::{Experiments, Group, LEADERS, MAPS};
use common::{table, uavs, Figures};
use std::fmt::Write;

/// The whole report and its figures.
pub fn render(e: &Experiments) -> (String, Figures) {
    let mut figs = Figures::new();
    let mut body = String::new();
    let mut claims: Vec<Vec<String>> = Vec::new();
    body += &runs_section(e);
    body += &parameters_section(e);
    body += &search::fig4(e, &mut figs, &mut claims);
    body += &search::fig5(e, &mut figs, &mut claims);
    body += &search::fig6(e, &mut figs, &mut claims);
    body += &fig7::fig7(e, &mut figs);
    body += &navigation::nav(e, &mut figs, &mut claims);
    body += &navigation::nav_study(e, &mut figs);
    body += &robustness::robustness(e, &mut figs, &mut claims);
    let mut md = String::from("# Shao et al. 2020, reproduced\n\n");
    md += "Written by `orchestrator report` from the run folders beside this file (made by \
           `launch-scripts/reproduce-paper.sh`). Every number below is computed from those runs: \
           `summary.json` for the headline figures, `metrics.csv` for the curves, `events.jsonl` \
           and `fields/` for Fig. 7. The paper's numbers are quoted from its text (Sections 4.3 \
           and 5.3). Medians and ranges (smallest–largest) are over the seeds of an experiment.\n\n";
    md += "## The paper's claims beside ours\n\n";
    md += &table(&["claim", "paper", "ours", "verdict"], &claims);
    md += "\n";
    md += &body;
    (md, figs)
}

fn runs_section(e: &Experiments) -> String {
    let mut rows = Vec::new();
    let mut add = |what: &str, g: &Group| {
        let mut r = vec![
            what.to_string(),
            format!("`{}`", g.rel),
            g.runs.len().to_string(),
            g.seed_text(),
            g.scenario().to_string(),
            g.runs[0].summary.strategy.clone(),
            g.steps().to_string(),
            g.how(),
        ];
        if !g.unfinished.is_empty() {
            r[2] += &format!(" ({} unfinished, left out: {})", g.unfinished.len(), g.unfinished.join(", "));
        }
        rows.push(r);
    };
    for (m, groups) in MAPS.iter().zip(&e.maps) {
        for g in groups.iter().flatten() {
            add(&format!("Figs. 4-6, {m}"), g);
        }
    }
    if let Some(f) = &e.fig7 {
        let g = Group { rel: crate::analysis::report::FIG7.into(), runs: vec![f.run.clone()], unfinished: vec![] };
        add("Fig. 7", &g);
    }
    for l in &e.losses {
        add(&format!("robustness, {} lost", uavs(l.k)), &l.group);
    }
    for (l, g) in LEADERS.iter().zip(&e.nav) {
        if let Some(g) = g {
            add(&format!("Figs. 9-10, {l} leader"), g);
        }
    }
    format!(
        "## Runs\n\n{}\nA multi-process run is byte-identical to the in-process run of the same scenario and seed \
         (tests/tests/equivalence.rs), so the two kinds of run give the same figures.\n\n",
        table(&["experiment", "folder", "runs", "seeds", "scenario", "strategy", "steps", "how"], &rows)
    )
}

/// Table 1 of the paper and the values the runs used.
fn parameters_section(e: &Experiments) -> String {
    let groups: Vec<&Group> = e.maps.iter().filter_map(|g| g[0].as_ref()).collect();
    if groups.is_empty() {
        return String::new();
    }
    let tables: Vec<&toml::Table> = groups.iter().map(|g| &g.runs[0].scenario).collect();
    let value = |t: &toml::Table, k: &str| -> String {
        match t.get(k) {
            Some(toml::Value::Array(a)) => a.len().to_string(),
            Some(toml::Value::String(s)) => s.clone(),
            Some(v) => v.to_string(),
            None => "–".into(),
        }
    };
    let table1: [(&str, &str, &str); 19] = [
        ("width", "map size", "50, 100"),
        ("targets", "number of targets (TarN)", "5, 20"),
        ("period", "revisit period T", "500, 800"),
        ("steps", "steps Nc", "3000, 10 000"),
        ("sd", "sensor radius SD", "4"),
        ("e_tau", "E_tau", "0.2"),
        ("g_tau", "G_tau", "0.2"),
        ("d_tau", "d_tau", "1"),
        ("e_eps", "E_eps", "0.2"),
        ("g_eps", "G_eps", "0.2"),
        ("d_eps", "d_eps", "1"),
        ("sigma0", "sigma_0", "2"),
        ("sigma_min", "sigma_min", "0.1"),
        ("d0", "D_0", "4"),
        ("q", "Q", "1"),
        ("lambda_ta", "lambda_Ta", "1"),
        ("lambda_th", "lambda_Th", "-0.3"),
        ("lambda_tr", "lambda_Tr", "0.3"),
        ("path_recovery", "path pheromone recovery", "none"),
    ];
    let own: [(&str, &str); 5] = [
        ("uavs", "number of UAVs"),
        ("obstacles", "obstacle areas"),
        ("p_random", "share of the random subgroup"),
        ("alpha", "alpha"),
        ("beta", "beta"),
    ];
    let mut head = vec!["key", "meaning", "paper (Table 1)"];
    let names: Vec<String> = groups.iter().map(|g| format!("{} runs", g.scenario())).collect();
    head.extend(names.iter().map(String::as_str));
    let mut rows: Vec<Vec<String>> = Vec::new();
    for (k, what, paper) in table1 {
        let mut r = vec![format!("`{k}`"), what.to_string(), paper.to_string()];
        r.extend(tables.iter().zip(&groups).map(|(t, g)| if k == "steps" { g.steps().to_string() } else { value(t, k) }));
        rows.push(r);
    }
    for (k, what) in own {
        let mut r = vec![format!("`{k}`"), what.to_string(), "not given".to_string()];
        r.extend(tables.iter().map(|t| value(t, k)));
        rows.push(r);
    }
    let mut s = format!(
        "## Parameters\n\nFrom each experiment's first run (`scenario.toml`; all runs of an experiment differ only in the seed). \
         The values the paper does not give are this project's choices, with their reasons in docs/MODEL.md section 3.\n\n{}\n",
        table(&head, &rows)
    );
    for g in &groups {
        if let Some(preset) = msgs::Scenario::preset(g.scenario()) {
            if g.steps() < preset.steps {
                let last_found = g.values(|s| s.first_all_found_step.map(f64::from)).into_iter().fold(0.0, f64::max);
                let revisits = spread(&g.values(|s| Some(s.revisits as f64)));
                let _ = writeln!(
                    s,
                    "The {} runs take {} of the paper's {} steps: the figures need no more (all targets are found by step {} in \
                     every run that finds them, coverage levels off long before the end, and the runs have {} revisits each \
                     (median) for Fig. 5).\n",
                    g.scenario(),
                    g.steps(),
                    preset.steps,
                    stats::steps(last_found),
                    revisits.map_or("no".to_string(), |r| stats::steps(r.median))
                );
            }
        }
    }
    s
}
