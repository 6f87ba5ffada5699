//! Section 4.3.3, robustness: UAVs lost for good.

use super::common::{figure_md, table, uavs, Figures, NOT_RUN};
use super::search::steps_to;
use crate::analysis::folder;
use crate::analysis::plot::{colour, size, Align, Axis, Canvas, Chart, Legend, Rect, Series};
use crate::analysis::report::stats::{self, frac, median_range, spread, Spread};
use crate::analysis::report::{Experiments, Group, Loss};
use crate::analysis::run_plots;
use std::fmt::Write;

pub(super) fn robustness(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
    let mut s = String::from("## Robustness (Section 4.3.3): UAVs lost for good\n\n");
    if e.losses.is_empty() {
        let _ = writeln!(s, "{NOT_RUN}no `robustness/<strategy>-lose-<K>/` runs.\n");
        return s;
    }
    let scenario = e.losses[0].group.scenario().to_string();
    let steps = e.losses[0].group.steps();
    let after: Vec<u32> = e.losses.iter().filter_map(|l| l.group.runs[0].summary.lost.as_ref().map(|x| x.after_step)).collect();
    // the intact runs of the same scenario and length count as K = 0
    let intact = |strategy: usize| -> Option<&Group> {
        e.maps.iter().filter_map(|m| m[strategy].as_ref()).find(|g| g.scenario() == scenario && g.steps() == steps)
    };
    let mut series: Vec<(String, Vec<(u32, &Group)>)> = Vec::new();
    for (i, st) in crate::analysis::report::STRATEGIES.iter().enumerate() {
        let mut v: Vec<(u32, &Group)> = intact(i).map(|g| (0, g)).into_iter().collect();
        v.extend(e.losses.iter().filter(|l| l.strategy == *st).map(|l: &Loss| (l.k, &l.group)));
        if !v.is_empty() {
            series.push((st.to_string(), v));
        }
    }
    let mut after_text = after.clone();
    after_text.sort_unstable();
    after_text.dedup();
    let _ = writeln!(
        s,
        "{scenario}, {steps} steps: the last K UAVs are lost after step {} and not replaced (`--lose-uavs K --lose-at S`); \
         coverage and targets found at the end, for the pheromone swarm and the exhaustive baseline. K = 0 are the intact runs of Figs. 4-6.\n",
        after_text.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(", ")
    );
    figs.push(("robustness".into(), robustness_figure(e, &series, &scenario, after_text.first().copied().unwrap_or(0))));
    let _ = writeln!(s, "{}", figure_md("Robustness", "robustness"));
    let (rows, loss_of) = robustness_rows(&series);
    s += &table(
        &[
            "UAVs lost",
            "strategy",
            "runs",
            "final coverage: median",
            "range",
            "targets found: median",
            "range",
            "runs that found all",
            "steps to 90 % coverage: median",
        ],
        &rows,
    );
    s += "\n";
    s += &robustness_claim(e, &series, &loss_of, claims);
    s
}

/// The series of the robustness section: per strategy, (UAVs lost, runs).
type LossSeries<'a> = Vec<(String, Vec<(u32, &'a Group)>)>;
/// Per strategy and UAVs lost: coverage lost against none lost, targets found, median steps to
/// 90 % coverage.
type LossOf = Vec<(String, u32, f64, f64, Option<f64>)>;

/// Final coverage and targets found against the UAVs lost, one band a strategy.
fn robustness_figure(e: &Experiments, series: &LossSeries, scenario: &str, after: u32) -> Canvas {
    let mut c = Canvas::new(1100, 430);
    c.text(550.0, 8.0, &format!("Robustness: {scenario}, UAVs lost after step {after}"), size::TITLE, colour::TEXT, Align::Centre);
    type Get = fn(&folder::Summary) -> Option<f64>;
    let panels: [(&str, &str, Get); 2] = [
        ("final coverage", "coverage", |s| Some(s.coverage)),
        ("targets found at the end", "targets found", |s| Some(s.targets_found as f64)),
    ];
    let kmax = series.iter().flat_map(|(_, v)| v.iter().map(|x| x.0)).max().unwrap_or(1);
    for (pi, (title, unit, get)) in panels.iter().enumerate() {
        let mut ch = Chart::new(*title, Axis::new("UAVs lost").range(-0.3, kmax as f64 + 0.3), Axis::new(*unit));
        ch.x.ticks = Some((0..=kmax).map(|k| (k as f64, k.to_string())).collect());
        ch.legend = Legend::BottomLeft;
        if pi == 0 {
            ch.y.range = Some((0.0, 1.0));
        } else {
            ch.y.range = Some((0.0, e.losses[0].group.runs[0].summary.targets as f64));
        }
        for (si, (name, v)) in series.iter().enumerate() {
            let col = colour::series(si * 3);
            let pts: Vec<(u32, Spread)> = v.iter().filter_map(|(k, g)| spread(&g.values(get)).map(|sp| (*k, sp))).collect();
            let xs: Vec<f64> = pts.iter().map(|p| p.0 as f64).collect();
            ch.add(
                Series::band(
                    "",
                    col,
                    &xs,
                    &pts.iter().map(|p| p.1.min).collect::<Vec<_>>(),
                    &pts.iter().map(|p| p.1.max).collect::<Vec<_>>(),
                )
                .with_alpha(0.2),
            );
            ch.add(
                Series::line(format!("{name}: median, min-max"), col, pts.iter().map(|p| (p.0 as f64, p.1.median)).collect())
                    .with_width(2.0),
            );
            ch.add(Series::points("", col, pts.iter().map(|p| (p.0 as f64, p.1.median)).collect(), 4.0));
        }
        c.chart(Rect::new(pi as i32 * 550, run_plots::HEAD, 550, 400), &ch);
    }
    c
}

/// The table rows of the robustness section, and what each loss cost.
fn robustness_rows(series: &LossSeries) -> (Vec<Vec<String>>, LossOf) {
    let mut rows = Vec::new();
    // (strategy, K, coverage lost against K = 0, targets found, median steps to 90 % coverage)
    let mut loss_of: LossOf = Vec::new();
    for (name, v) in series {
        let base = v.iter().find(|x| x.0 == 0).and_then(|(_, g)| spread(&g.values(|s| Some(s.coverage)))).map(|s| s.median);
        for (k, g) in v {
            let cov = spread(&g.values(|s| Some(s.coverage)));
            let found = spread(&g.values(|s| Some(s.targets_found as f64)));
            let all = g.values(|s| s.first_all_found_step.map(f64::from));
            let (cm, cr) = median_range(cov, frac);
            let (fm, fr) = median_range(found, stats::steps);
            rows.push(vec![
                k.to_string(),
                name.clone(),
                g.runs.len().to_string(),
                cm,
                cr,
                fm,
                fr,
                format!("{} of {}", all.len(), g.runs.len()),
                steps_to(g, 0.9),
            ]);
            if let (Some(b), Some(c)) = (base, cov) {
                let to90: Vec<f64> =
                    g.runs.iter().filter_map(|r| stats::first_reaching(&r.coverage(), 0.9).map(|i| (i + 1) as f64)).collect();
                let to90 = if to90.len() == g.runs.len() { spread(&to90).map(|s| s.median) } else { None };
                loss_of.push((name.clone(), *k, b - c.median, found.map_or(0.0, |f| f.median), to90));
            }
        }
    }
    (rows, loss_of)
}

/// What the losses say of the claim of Section 4.3.3 (text, and its row of the claims table).
fn robustness_claim(e: &Experiments, series: &LossSeries, loss_of: &LossOf, claims: &mut Vec<Vec<String>>) -> String {
    let mut s = String::new();
    let ks: Vec<u32> = e.losses.iter().map(|l| l.k).filter(|&k| k > 0).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    let mut holds = 0;
    let mut compared = 0;
    let mut parts = Vec::new();
    for k in &ks {
        let p = loss_of.iter().find(|x| x.0 == "pheromone" && x.1 == *k);
        let x = loss_of.iter().find(|x| x.0 == "exhaustive" && x.1 == *k);
        if let (Some(p), Some(x)) = (p, x) {
            compared += 1;
            if p.2 < x.2 && p.3 >= x.3 {
                holds += 1;
            }
            let slower = match (loss_of.iter().find(|x| x.0 == "pheromone" && x.1 == 0).and_then(|b| b.4), p.4) {
                (Some(b), Some(now)) => {
                    format!("; the swarm reaches 90 % coverage at step {} instead of {}", stats::steps(now), stats::steps(b))
                }
                _ => String::new(),
            };
            parts.push(format!(
                "with {} lost the swarm's final coverage falls by {} and the baseline's by {} (targets found {} against {}{slower})",
                uavs(*k),
                frac(p.2),
                frac(x.2),
                stats::steps(p.3),
                stats::steps(x.3)
            ));
        }
    }
    let baseline_finds = series
        .iter()
        .find(|(n, _)| n == "exhaustive")
        .and_then(|(_, v)| v.first())
        .map(|(k, g)| (*k, spread(&g.values(|s| Some(s.targets_found as f64))), g.runs[0].summary.targets));
    if let Some((k, Some(f), n)) = baseline_finds {
        let _ = writeln!(
            s,
            "The baseline follows its route and nothing else, so it visits a target only when the route passes over the target's \
             cell: {} it finds {} of the {n} targets.\n",
            if k == 0 { "intact".to_string() } else { format!("with {} lost", uavs(k)) },
            stats::steps(f.median)
        );
    }
    if compared > 0 {
        let _ = writeln!(
            s,
            "Measured against the intact runs, {}. The claim of Section 4.3.3 (the fixed routes lose efficiency quickly, the swarm \
             adapts) {} here: {holds} of {compared} cases show the swarm losing less coverage and finding at least as many targets.\n",
            parts.join("; "),
            if holds == compared {
                "holds"
            } else if holds > 0 {
                "holds in part"
            } else {
                "does not hold"
            }
        );
        claims.push(vec![
            "robustness: the swarm adapts to lost UAVs, fixed routes do not (Section 4.3.3)".into(),
            "stated, not measured".into(),
            format!("{holds} of {compared} loss levels: the swarm loses less coverage and finds at least as many targets"),
            if holds == compared {
                "holds"
            } else if holds > 0 {
                "holds in part"
            } else {
                "differs"
            }
            .into(),
        ]);
    } else {
        let _ = writeln!(s, "The two strategies cannot be compared: their intact runs or their loss runs are missing.\n");
    }
    s
}
