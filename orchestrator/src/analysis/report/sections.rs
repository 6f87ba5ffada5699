//! The text and figures of `REPORT.md`, section by section, from [`Experiments`]. Pure: the
//! figures come back as canvases with their file names.

use super::stats::{self, band, frac, median_range, spread, Spread};
use super::{Experiments, Group, Loss, LEADERS, MAPS, PAPER_ALL_FOUND_50, PAPER_ARRIVAL, PAPER_FIG7C, PAPER_REVISIT_50};
use crate::analysis::folder;
use crate::analysis::plot::chart::nice_step;
use crate::analysis::plot::map;
use crate::analysis::plot::{colour, size, Align, Axis, Canvas, Chart, Guide, Legend, Rect, Series};
use crate::analysis::run_plots;
use std::fmt::Write;

/// Each figure's file stem (`figures/STEM.png` and `figures/STEM.svg`) and canvas.
type Figures = Vec<(String, Canvas)>;

/// The markdown of a figure: the SVG shown, the PNG linked beside it.
fn figure_md(alt: &str, stem: &str) -> String {
    format!("![{alt}](figures/{stem}.svg)\n\n[PNG](figures/{stem}.png)\n")
}

const NOT_RUN: &str = "**Not run**: ";

/// A markdown table.
fn table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|{}\n", head.join(" | "), "---|".repeat(head.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

/// "1 UAV", "3 UAVs".
fn uavs(k: u32) -> String {
    format!("{k} UAV{}", if k == 1 { "" } else { "s" })
}

fn pct(part: usize, whole: usize) -> String {
    if whole == 0 {
        "–".into()
    } else {
        format!("{:.0} %", 100.0 * part as f64 / whole as f64)
    }
}

/// The whole report and its figures.
pub fn render(e: &Experiments) -> (String, Figures) {
    let mut figs = Figures::new();
    let mut body = String::new();
    let mut claims: Vec<Vec<String>> = Vec::new();
    body += &runs_section(e);
    body += &parameters_section(e);
    body += &fig4(e, &mut figs, &mut claims);
    body += &fig5(e, &mut figs, &mut claims);
    body += &fig6(e, &mut figs, &mut claims);
    body += &fig7(e, &mut figs);
    body += &nav(e, &mut figs, &mut claims);
    body += &nav_study(e, &mut figs);
    body += &robustness(e, &mut figs, &mut claims);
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
        let g = Group { rel: super::FIG7.into(), runs: vec![f.run.clone()], unfinished: vec![] };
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

/// A mean line over a min–max band.
fn band_series(ch: &mut Chart, b: &stats::Band, col: crate::analysis::plot::Rgb, name: &str) {
    ch.add(Series::band("", col, &b.x, &b.min, &b.max).with_alpha(0.22));
    ch.add(Series::line(name, col, b.x.iter().copied().zip(b.mean.iter().copied()).collect()).with_width(2.0));
}

/// Where to end a curve's x axis: a nice round step past `last` (the last step at which
/// anything changes), at most `steps`.
fn x_limit(last: u32, steps: u32) -> f64 {
    let want = (last as f64 * 1.3).max(10.0);
    let step = nice_step(want, 6);
    ((want / step).ceil() * step).min(steps as f64)
}

fn canvas(ch: &Chart) -> Canvas {
    let mut c = Canvas::new(run_plots::CHART.0, run_plots::CHART.1);
    let r = c.rect();
    ch.draw(&mut c, r);
    c
}

fn map_label(m: &str, g: &Group) -> String {
    format!("{m} ({} targets, {} UAVs)", g.runs[0].summary.targets, g.runs[0].summary.uavs)
}

fn fig4(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
    let mut s = String::from("## Fig. 4: target acquisition\n\nTargets found (first visits) against step: mean over the seeds, with the band from the smallest to the largest count.\n\n");
    let mut rows = Vec::new();
    for (m, groups) in MAPS.iter().zip(&e.maps) {
        let Some(g) = &groups[0] else {
            let _ = writeln!(s, "{NOT_RUN}no `{m}/pheromone/` runs.\n");
            continue;
        };
        let x: Vec<f64> = (1..=g.steps()).map(f64::from).collect();
        let b = band(&x, &g.runs.iter().map(|r| r.found()).collect::<Vec<_>>());
        let all = g.values(|s| s.first_all_found_step.map(f64::from));
        let never = g.runs.len() - all.len();
        let sp = spread(&all);
        let last_change = g
            .runs
            .iter()
            .map(|r| r.metrics.iter().rev().find(|m| m.targets_found != r.summary.targets_found).map_or(0, |m| m.step + 1))
            .max()
            .unwrap_or(0);
        let xmax = x_limit(last_change, g.steps());
        let mut ch = Chart::new(
            format!("Fig. 4: targets found, {m}"),
            Axis::new("step").range(0.0, xmax),
            Axis::new("targets found").range(0.0, g.runs[0].summary.targets as f64),
        );
        ch.legend = Legend::BottomRight;
        let mut bb = b.clone();
        bb.x.insert(0, 0.0);
        bb.mean.insert(0, 0.0);
        bb.min.insert(0, 0.0);
        bb.max.insert(0, 0.0);
        band_series(&mut ch, &bb, colour::series(0), &format!("mean of {} runs (band: min-max)", g.runs.len()));
        if *m == "paper-50" {
            ch.guides.push(Guide {
                vertical: true,
                at: PAPER_ALL_FOUND_50 as f64,
                label: format!("paper: all by {PAPER_ALL_FOUND_50}"),
                colour: colour::series(3),
            });
        }
        let name = format!("fig4_{m}");
        let _ = writeln!(s, "{}", figure_md(&format!("Fig. 4, {m}"), &name));
        figs.push((name, canvas(&ch)));
        let (med, range) = median_range(sp, stats::steps);
        let paper = if *m == "paper-50" { format!("{PAPER_ALL_FOUND_50} (one run, Fig. 7a)") } else { "not given".into() };
        rows.push(vec![map_label(m, g), g.runs.len().to_string(), med.clone(), range.clone(), never.to_string(), paper]);
        if *m == "paper-50" {
            let verdict = match sp {
                None => "never all found".to_string(),
                Some(sp) if sp.min <= PAPER_ALL_FOUND_50 as f64 && PAPER_ALL_FOUND_50 as f64 <= sp.max => {
                    "the paper's step lies in our range".into()
                }
                Some(sp) if sp.max < PAPER_ALL_FOUND_50 as f64 => "sooner than the paper on every seed".into(),
                Some(sp) if sp.min > PAPER_ALL_FOUND_50 as f64 => "later than the paper on every seed".into(),
                Some(_) => unreachable!("the cases above cover every range"),
            };
            claims.push(vec![
                "all 5 targets of the 50x50 map first found (Fig. 7a)".into(),
                format!("step {PAPER_ALL_FOUND_50}"),
                format!("step {med} (range {range}; {never} of {} runs never)", g.runs.len()),
                verdict,
            ]);
        }
    }
    s += &table(&["map", "runs", "all targets found by step: median", "range", "runs that never found all", "paper"], &rows);
    s += "\n";
    if let Some(g) = &e.maps[0][0] {
        if let Some(sp) = spread(&g.values(|s| s.first_all_found_step.map(f64::from))) {
            let p = PAPER_ALL_FOUND_50 as f64;
            let sentence = if sp.min <= p && p <= sp.max {
                format!("The paper's single run (all five by step {PAPER_ALL_FOUND_50}) lies within our range.")
            } else {
                format!(
                    "We differ: our swarm finds all five targets {} than the paper's single run (median {} against {PAPER_ALL_FOUND_50}). \
                     The paper gives neither its number of UAVs nor their start cells nor its obstacle layout; paper-50 has {} UAVs \
                     on a launch line and the layout of docs/MODEL.md section 3, so the number compares the shape of the result, \
                     not the same experiment.",
                    if sp.median < p { "sooner" } else { "later" },
                    stats::steps(sp.median),
                    g.runs[0].summary.uavs
                )
            };
            let _ = writeln!(s, "{sentence}\n");
        }
    }
    for (m, groups) in MAPS.iter().zip(&e.maps) {
        let Some(g) = &groups[0] else { continue };
        if let (Some(early), Some(late)) = find_gaps(g) {
            let verdict = if late > 1.25 * early {
                "as in the paper (Section 4.3.1), a new target takes longer to find later on"
            } else if late < 0.8 * early {
                "unlike the paper (Section 4.3.1), later targets come faster, not slower"
            } else {
                "unlike the paper (Section 4.3.1), later targets do not take markedly longer to find"
            };
            let _ = writeln!(
                s,
                "On {m}, {verdict}: the mean gap between first finds is {} steps over the first half of the targets and {} over the \
                 second (medians over the seeds).\n",
                stats::mean_steps(early),
                stats::mean_steps(late)
            );
        }
    }
    s
}

/// The median over the runs of the mean gap between successive first finds, over the first
/// half of the targets and over the second half (runs that found all only).
pub fn find_gaps(g: &Group) -> (Option<f64>, Option<f64>) {
    let (mut early, mut late) = (Vec::new(), Vec::new());
    for r in &g.runs {
        let mut t: Vec<f64> = r.summary.first_found_step.iter().map(|x| x.map(f64::from)).collect::<Option<Vec<f64>>>().unwrap_or_default();
        if t.len() < 2 {
            continue;
        }
        t.sort_by(f64::total_cmp);
        // gaps from step 0 to the first find, then between finds
        let gaps: Vec<f64> = std::iter::once(t[0]).chain(t.windows(2).map(|w| w[1] - w[0])).collect();
        let half = gaps.len() / 2;
        early.push(gaps[..half].iter().sum::<f64>() / half as f64);
        late.push(gaps[half..].iter().sum::<f64>() / (gaps.len() - half) as f64);
    }
    (spread(&early).map(|s| s.median), spread(&late).map(|s| s.median))
}

/// The share of `v` below `lo`, within `[lo, hi]` and above `hi`.
pub fn shares(v: &[u32], lo: u32, hi: u32) -> (usize, usize, usize) {
    let below = v.iter().filter(|&&x| x < lo).count();
    let above = v.iter().filter(|&&x| x > hi).count();
    (below, v.len() - below - above, above)
}

fn fig5(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
    let mut s = String::from("## Fig. 5: revisit response\n\nThe response of each revisit (steps from the revisit signal to the visit), in the order of the revisits of a run: every run's responses as dots, their mean at each revisit as a line.\n\n");
    let (lo, hi) = PAPER_REVISIT_50;
    let mut rows = Vec::new();
    let mut after = String::new();
    for (m, groups) in MAPS.iter().zip(&e.maps) {
        let Some(g) = &groups[0] else {
            let _ = writeln!(s, "{NOT_RUN}no `{m}/pheromone/` runs.\n");
            continue;
        };
        let per_run: Vec<&Vec<u32>> = g.runs.iter().map(|r| &r.summary.revisit_response.all).collect();
        let pooled: Vec<u32> = per_run.iter().flat_map(|v| v.iter().copied()).collect();
        let longest = per_run.iter().map(|v| v.len()).max().unwrap_or(0);
        let xs: Vec<f64> = (1..=longest).map(|k| k as f64).collect();
        let b = band(&xs, &per_run.iter().map(|v| v.iter().map(|&x| x as f64).collect()).collect::<Vec<_>>());
        let mut ch = Chart::new(format!("Fig. 5: revisit responses, {m}"), Axis::new("revisit (in order)"), Axis::new("response (steps)"));
        ch.legend = Legend::TopLeft;
        if pooled.is_empty() {
            ch.note = Some("no revisits in these runs".into());
            ch.x.range = Some((0.0, 1.0));
            ch.y.range = Some((0.0, 1.0));
        } else {
            ch.x.range = Some((0.0, longest as f64 + 1.0));
            let dots: Vec<(f64, f64)> =
                per_run.iter().flat_map(|v| v.iter().enumerate().map(|(k, &r)| ((k + 1) as f64, r as f64))).collect();
            ch.add(
                Series::points(format!("each revisit ({} runs)", g.runs.len()), colour::lighten(colour::series(0), 0.35), dots, 2.5)
                    .with_alpha(0.6),
            );
            ch.add(
                Series::line("mean at each revisit", colour::series(3), b.x.iter().copied().zip(b.mean.iter().copied()).collect())
                    .with_width(2.0),
            );
            if *m == "paper-50" {
                for (v, l) in [(lo, format!("paper: {lo}")), (hi, format!("paper: {hi}"))] {
                    ch.guides.push(Guide { vertical: false, at: v as f64, label: l, colour: colour::series(2) });
                }
            }
        }
        let name = format!("fig5_{m}");
        let _ = writeln!(s, "{}", figure_md(&format!("Fig. 5, {m}"), &name));
        figs.push((name, canvas(&ch)));
        let sp = spread(&pooled.iter().map(|&x| x as f64).collect::<Vec<_>>());
        let (med, range) = median_range(sp, stats::steps);
        let (b20, mid, a80) = shares(&pooled, lo, hi);
        let n = pooled.len();
        let paper = if *m == "paper-50" { format!("mostly {lo}–{hi} steps") } else { "the first revisits take longer".into() };
        rows.push(vec![
            map_label(m, g),
            g.runs.len().to_string(),
            n.to_string(),
            med.clone(),
            range.clone(),
            pct(b20, n),
            pct(mid, n),
            pct(a80, n),
            paper,
        ]);
        if *m == "paper-100" && n > 0 {
            let first: Vec<f64> = per_run.iter().flat_map(|v| v.iter().take(3).map(|&x| x as f64)).collect();
            let rest: Vec<f64> = per_run.iter().flat_map(|v| v.iter().skip(3).map(|&x| x as f64)).collect();
            if let (Some(f), Some(r)) = (spread(&first), spread(&rest)) {
                let how = if f.mean > r.mean { "As in the paper, the first" } else { "Unlike the paper, the first" };
                let _ = writeln!(
                    after,
                    "{how} three revisits of a {m} run take {} than the later ones (mean response {} against {} steps); the paper \
                     puts it down to unvisited areas drawing the UAVs away.\n",
                    if f.mean > r.mean { "longer" } else { "no longer" },
                    stats::mean_steps(f.mean),
                    stats::mean_steps(r.mean)
                );
            }
        }
        if *m == "paper-50" && n > 0 {
            let verdict = if mid * 2 > n { "holds" } else { "differs" };
            claims.push(vec![
                "50x50 revisit responses (Fig. 5a)".into(),
                format!("mostly {lo}–{hi} steps"),
                format!("{} of {n} within {lo}–{hi}, {} below, {} above; median {med}", pct(mid, n), pct(b20, n), pct(a80, n)),
                verdict.into(),
            ]);
            let why = if mid * 2 > n {
                format!("As in the paper, most responses lie within {lo}–{hi} steps.")
            } else if b20 >= a80 {
                format!(
                    "We differ: most of our responses are shorter than {lo} steps. A likely reason: a UAV that passes within its sensor \
                     radius of a signalling target goes straight to it (target seeking, Algorithm 1 line 3), and with {} UAVs on \
                     this map one is often near; the slow responses come when none is, since the target pheromone \
                     (E = G = 0.2) reaches only a few cells.",
                    g.runs[0].summary.uavs
                )
            } else {
                format!("We differ: most of our responses are longer than {hi} steps.")
            };
            let _ = writeln!(after, "{why}\n");
        }
    }
    let _ = writeln!(
        s,
        "{}",
        table(
            &[
                "map",
                "runs",
                "revisits",
                "response: median",
                "range",
                format!("below {lo}").as_str(),
                format!("{lo}–{hi}").as_str(),
                format!("above {hi}").as_str(),
                "paper"
            ],
            &rows
        )
    );
    s += &after;
    s
}

/// The median step at which the runs' coverage reaches `level`, or how many never do.
fn steps_to(g: &Group, level: f64) -> String {
    let v: Vec<f64> = g.runs.iter().filter_map(|r| stats::first_reaching(&r.coverage(), level).map(|i| (i + 1) as f64)).collect();
    if v.len() == g.runs.len() {
        median_range(spread(&v), stats::steps).0
    } else {
        format!("never in {} of {} runs", g.runs.len() - v.len(), g.runs.len())
    }
}

/// Coverage at `step` (1-based) of every run.
fn coverage_at(g: &Group, step: u32) -> Vec<f64> {
    g.runs.iter().filter_map(|r| r.metrics.get(step as usize - 1).map(|m| m.coverage)).collect()
}

fn fig6(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
    let mut s = String::from("## Fig. 6: global coverage beside the exhaustive search\n\nCovered free cells against step: the pheromone swarm's mean over the seeds with its min–max band, and the exhaustive-search baseline (one boustrophedon lane per band of the map, the same movement model; it draws no random numbers, so every seed gives the same run).\n\n");
    let mut rows = Vec::new();
    for (m, groups) in MAPS.iter().zip(&e.maps) {
        let [p, x] = groups;
        if p.is_none() && x.is_none() {
            let _ = writeln!(s, "{NOT_RUN}no `{m}/` runs.\n");
            continue;
        }
        let steps = p.iter().chain(x.iter()).map(|g| g.steps()).min().unwrap_or(1);
        let xs: Vec<f64> = (1..=steps).map(f64::from).collect();
        let bands: Vec<Option<stats::Band>> =
            [p, x].iter().map(|g| g.as_ref().map(|g| band(&xs, &g.runs.iter().map(|r| r.coverage()).collect::<Vec<_>>()))).collect();
        let level = |g: &Group| -> u32 {
            g.runs
                .iter()
                .filter_map(|r| stats::first_reaching(&r.coverage(), r.summary.coverage * 0.995))
                .max()
                .map_or(steps, |i| i as u32 + 1)
        };
        let last = p.iter().chain(x.iter()).map(level).max().unwrap_or(steps);
        let xmax = x_limit(last, steps);
        let mut ch =
            Chart::new(format!("Fig. 6: global coverage, {m}"), Axis::new("step").range(0.0, xmax), Axis::new("coverage").range(0.0, 1.0));
        ch.legend = Legend::BottomRight;
        for (i, (b, g)) in bands.iter().zip([p, x]).enumerate() {
            if let (Some(b), Some(g)) = (b, g) {
                let what = if i == 0 { "pheromone" } else { "exhaustive" };
                band_series(&mut ch, b, colour::series(i * 3), &format!("{what} ({} runs)", g.runs.len()));
            }
        }
        let name = format!("fig6_{m}");
        let _ = writeln!(
            s,
            "{}\nSteps 0–{xmax} shown; after that every curve stays within 0.5 % of its final value.\n",
            figure_md(&format!("Fig. 6, {m}"), &name)
        );
        figs.push((name, canvas(&ch)));
        let checkpoints: Vec<u32> = [50, 100, 250, 500, 1000].into_iter().filter(|&c| c < steps).collect();
        for (what, g) in [("pheromone", p), ("exhaustive", x)] {
            let Some(g) = g else {
                rows.push(vec![m.to_string(), what.into(), "not run".into(), String::new(), String::new(), String::new(), String::new()]);
                continue;
            };
            let at: Vec<String> = checkpoints
                .iter()
                .map(|&c| format!("{c}: {}", spread(&coverage_at(g, c)).map_or("–".into(), |s| frac(s.median))))
                .collect();
            let (med, range) = median_range(spread(&g.values(|s| Some(s.coverage))), frac);
            rows.push(vec![m.to_string(), what.into(), g.runs.len().to_string(), at.join(", "), med, range, steps_to(g, 0.9)]);
        }
        if let (Some(bp), Some(bx)) = (&bands[0], &bands[1]) {
            let n = bp.mean.len().min(bx.mean.len());
            let above = (0..n).filter(|&i| bp.mean[i] > bx.mean[i]).count();
            let below = (0..n).filter(|&i| bp.mean[i] < bx.mean[i]).count();
            let end =
                (p.as_ref().map(|g| spread(&g.values(|s| Some(s.coverage)))), x.as_ref().map(|g| spread(&g.values(|s| Some(s.coverage)))));
            let (pe, xe) = (end.0.flatten().map_or(f64::NAN, |s| s.median), end.1.flatten().map_or(f64::NAN, |s| s.median));
            let last_below = (0..n).rev().find(|&i| bp.mean[i] < bx.mean[i]).map(|i| i + 1);
            let lanes = x
                .as_ref()
                .and_then(|g| g.runs[0].scenario.get("sd").and_then(toml::Value::as_integer))
                .map_or("2 SD + 1".to_string(), |sd| (2 * sd + 1).to_string());
            let flat = x.as_ref().map_or(steps, level);
            let where_below = match last_below {
                None => "never below it".to_string(),
                Some(l) => format!("below it at {below} steps, none after step {l}"),
            };
            let _ = writeln!(
                s,
                "On {m} the swarm's mean coverage is above the baseline's at {} of the {n} steps and {where_below}; at the end it \
                 is {} against {}. {} The paper's baseline grows linearly over its whole run (Fig. 6); ours levels off by step {flat}: \
                 each UAV sweeps only its own band of the map, on lanes {lanes} cells apart, then goes back and forth over it, and the \
                 cells no lane passes near stay uncovered (the paper does not describe its baseline's routes).\n",
                pct(above, n),
                frac(pe),
                frac(xe),
                if above * 10 >= n * 9 && pe >= xe {
                    "As the paper claims, the swarm covers more."
                } else {
                    "We differ from the paper's \"wider coverage\" here."
                }
            );
            claims.push(vec![
                format!("coverage above the exhaustive search, {m} (Fig. 6)"),
                "above, the baseline linear".into(),
                format!(
                    "mean above at {} of the steps, below at {}; final {} against {}",
                    pct(above, n),
                    pct(below, n),
                    frac(pe),
                    frac(xe)
                ),
                if above * 10 >= n * 9 && pe >= xe {
                    "holds"
                } else if above > below {
                    "mostly holds"
                } else {
                    "differs"
                }
                .into(),
            ]);
        }
    }
    let head: Vec<String> = vec![
        "map".into(),
        "strategy".into(),
        "runs".into(),
        "coverage at step (median)".into(),
        "final coverage: median".into(),
        "range".into(),
        "steps to 90 %: median".into(),
    ];
    let h: Vec<&str> = head.iter().map(String::as_str).collect();
    s += &table(&h, &rows);
    s += "\n";
    s
}

fn fig7(e: &Experiments, figs: &mut Figures) -> String {
    let mut s = String::from("## Fig. 7: paths and pheromones of one 50x50 run\n\n");
    let Some(f) = &e.fig7 else {
        let _ = writeln!(s, "{NOT_RUN}no `fig7/` run.\n");
        return s;
    };
    let (a, b) = super::fig7_steps_of(&f.run.summary, &f.events);
    let layer = f.world.layer();
    let cell = map::cell_for(layer.width, layer.height, 340);
    let (pw, ph) = map::panel_size(layer.width, layer.height, cell, true, map::BAR);
    let mut c = Canvas::new(2 * pw as u32, (run_plots::HEAD + 2 * ph) as u32);
    let head = format!("Fig. 7: {} seed {}", f.run.summary.scenario, f.run.summary.seed);
    c.text(pw as f64, 8.0, &head, size::TITLE, colour::TEXT, Align::Centre);
    let panel = |i: i32| run_plots::panel(i as usize, pw, ph);
    let missing = |c: &mut Canvas, r: Rect, what: &str| {
        c.text_middle((r.x + r.w / 2) as f64, (r.y + r.h / 2) as f64, what, size::LABEL, colour::TEXT, Align::Centre);
    };
    match (a, &f.found) {
        (Some(a), Some(fa)) => {
            run_plots::draw_paths(&mut c, panel(0), &layer, &f.traj, a, &format!("(a) paths, steps 0-{a}"));
            map::heatmap(&mut c, panel(1), &format!("(b) path pheromone σ, step {a}"), &layer, &fa.path);
        }
        (Some(a), None) => {
            missing(&mut c, panel(0), &format!("(a), (b): no fields dumped at step {a}"));
        }
        (None, _) => missing(&mut c, panel(0), "(a), (b): the run never found all targets"),
    }
    match (b, &f.revisit) {
        (Some(b), Some(fb)) => {
            map::heatmap(&mut c, panel(2), &format!("(c) target pheromone τ, step {b}"), &layer, &fb.target);
            let title = format!("(d) {}", run_plots::eq9_title(f.lambdas));
            map::heatmap(&mut c, panel(3), &title, &layer, &fb.weighted(f.lambdas));
        }
        (Some(b), None) => missing(&mut c, panel(2), &format!("(c), (d): no fields dumped at step {b}")),
        (None, _) => missing(&mut c, panel(2), "(c), (d): no revisit signal in this run"),
    }
    figs.push(("fig7".into(), c));
    let _ = writeln!(s, "{}", figure_md("Fig. 7", "fig7"));
    let on = b.map(|b| super::signals_on(&f.events, b));
    let rows = vec![
        vec![
            "(a), (b): all targets first found".into(),
            a.map_or("never".into(), |a| format!("step {a}")),
            format!("step {PAPER_ALL_FOUND_50}"),
        ],
        vec![
            "(c), (d): revisit signals on".into(),
            match (b, on) {
                (Some(b), Some(n)) => format!("step {b}: {n} targets signalling"),
                _ => "no signal in the run".into(),
            },
            format!("step {}: {} targets", PAPER_FIG7C.0, PAPER_FIG7C.1),
        ],
    ];
    s += &table(&["panel", "ours", "paper"], &rows);
    let _ = writeln!(
        s,
        "\nPanel (c) is drawn at the last step of the first stretch with the most revisit signals on at once, when their target \
         pheromone has built up longest. The path pheromone of (b) is low almost everywhere: Eq. (7) as printed lowers `sigma` \
         more at distance 4 than at distance 1 (docs/MODEL.md section 2), so a UAV's wake is wide and `sigma` sits at \
         `sigma_min` wherever the swarm has been.\n"
    );
    s
}

fn nav(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
    let mut s = String::from("## Figs. 9 and 10: navigation with vector and with scalar pheromones\n\n");
    let [v, sc] = &e.nav;
    if v.is_none() && sc.is_none() {
        let _ = writeln!(s, "{NOT_RUN}no `{}/vector/` or `{}/scalar/` runs.\n", super::NAV, super::NAV);
        return s;
    }
    let mut rows = Vec::new();
    let mut meds: [Option<Spread>; 2] = [None, None];
    for (i, (l, g)) in LEADERS.iter().zip([v, sc]).enumerate() {
        let paper = if i == 0 { PAPER_ARRIVAL.0 } else { PAPER_ARRIVAL.1 };
        let Some(g) = g else {
            rows.push(vec![l.to_string(), "not run".into(), String::new(), String::new(), String::new(), paper.to_string()]);
            continue;
        };
        let vals = g.values(|s| s.leader_arrival().map(f64::from));
        let sp = spread(&vals);
        meds[i] = sp;
        let (med, range) = median_range(sp, stats::steps);
        rows.push(vec![
            l.to_string(),
            g.runs.len().to_string(),
            format!("{} of {}", vals.len(), g.runs.len()),
            med,
            range,
            paper.to_string(),
        ]);
    }
    let title = |p: &super::NavPicture| {
        let when = p.arrival.map_or(format!("never arrived, steps 0-{}", p.steps), |a| format!("leader arrives at step {a}"));
        format!("{} pheromones: {when}", p.leader)
    };
    let upto = |p: &super::NavPicture| p.arrival.unwrap_or(p.steps);
    if let Some(p) = e.nav_pictures.iter().find(|p| p.leader == "vector") {
        let (c, _) = run_plots::paths_canvas(&p.world.layer(), &p.traj, upto(p), &format!("Fig. 9: seed {}, {}", p.seed, title(p)));
        figs.push(("fig9".into(), c));
        let _ = writeln!(s, "{}", figure_md("Fig. 9", "fig9"));
    }
    if let Some(first) = e.nav_pictures.first() {
        let layer = first.world.layer();
        let cell = map::cell_for(layer.width, layer.height, 420);
        let (pw, ph) = map::panel_size(layer.width, layer.height, cell, true, 0);
        let mut c = Canvas::new(2 * pw as u32, (run_plots::HEAD + ph) as u32);
        c.text(pw as f64, 8.0, &format!("Fig. 10: seed {}", first.seed), size::TITLE, colour::TEXT, Align::Centre);
        for (i, p) in e.nav_pictures.iter().enumerate() {
            let letter = if i == 0 { "(a)" } else { "(b)" };
            run_plots::draw_paths(
                &mut c,
                Rect::new(i as i32 * pw, run_plots::HEAD, pw, ph),
                &p.world.layer(),
                &p.traj,
                upto(p),
                &format!("{letter} {}", title(p)),
            );
        }
        figs.push(("fig10".into(), c));
        let _ = writeln!(s, "{}", figure_md("Fig. 10", "fig10"));
    }
    s += &table(&["leader", "runs", "arrived", "arrival step: median", "range", "paper"], &rows);
    s += "\n";
    if let (Some(a), Some(b)) = (v, sc) {
        let (mut first_v, mut first_s, mut ties) = (0, 0, 0);
        for ra in &a.runs {
            if let Some(rb) = b.runs.iter().find(|r| r.summary.seed == ra.summary.seed) {
                match (ra.summary.leader_arrival(), rb.summary.leader_arrival()) {
                    (Some(x), Some(y)) if x < y => first_v += 1,
                    (Some(x), Some(y)) if x > y => first_s += 1,
                    (Some(_), None) => first_v += 1,
                    (None, Some(_)) => first_s += 1,
                    _ => ties += 1,
                }
            }
        }
        let dist = e.nav_pictures.first().map(|p| &p.world).and_then(|w| {
            let leader = w.leader.unwrap_or(0);
            let st = w.uavs.iter().find(|u| u.id == leader)?;
            let c = w.target_region?.centre;
            let (dx, dy) = (f64::from(c[0] - st.x), f64::from(c[1] - st.y));
            Some((dx.powi(2) + dy.powi(2)).sqrt())
        });
        let _ = writeln!(
            s,
            "Over the seeds both modes ran, the vector leader arrives first on {first_v}, the scalar leader on {first_s}, \
             and they tie on {ties}.{} The paper's single layout is not given (nor its start, region, guiding field or \
             follower radius; docs/MODEL.md section 5 lists our choices), so its 67 and 102 compare as an ordering, not as numbers.\n",
            dist.map_or(String::new(), |d| format!(" The leader starts {d:.1} cells (straight line) from the region centre."))
        );
        let pairs = first_v + first_s + ties;
        let verdict = if first_v > first_s && ties * 2 < pairs {
            "holds"
        } else if first_v > first_s {
            "holds weakly: mostly ties"
        } else if first_v == first_s {
            "no difference"
        } else {
            "differs"
        };
        claims.push(vec![
            "leader arrival, vector against scalar pheromones (Fig. 10)".into(),
            format!("{} against {} steps", PAPER_ARRIVAL.0, PAPER_ARRIVAL.1),
            format!(
                "median {} against {}; vector first on {first_v}, scalar on {first_s}, ties {ties}",
                meds[0].map_or("–".into(), |m| stats::steps(m.median)),
                meds[1].map_or("–".into(), |m| stats::steps(m.median))
            ),
            verdict.into(),
        ]);
    }
    s
}

fn nav_study(e: &Experiments, figs: &mut Figures) -> String {
    use crate::analysis::nav_study as ns;
    let mut s = String::from("## Where vector pheromones beat scalar ones: the navigation study\n\n");
    let Some(rows) = &e.nav_study else {
        let _ = writeln!(s, "{NOT_RUN}no `{}/study.csv` (`orchestrator nav-study --out DIR/{}`).\n", super::NAV_STUDY, super::NAV_STUDY);
        return s;
    };
    let sums = ns::summarise(rows);
    let seeds = sums.iter().map(|k| k.modes[0].runs).max().unwrap_or(0);
    let _ = writeln!(
        s,
        "`orchestrator nav-study`: nav-100's leader, followers and guiding field on {} map kinds drawn from each seed ({} seeds each, \
         in-process), the region's centre 70 cells from the start; the kinds are described in docs/MODEL.md section 5. \
         Trapped = no arrival within the step limit; path / line = the leader's path length over the straight line from its \
         start to the region's centre, over the runs that arrived.\n",
        sums.len(),
        seeds
    );
    figs.push(("nav_study".into(), ns::figure(rows, "Navigation study: vector against scalar pheromones")));
    let _ = writeln!(s, "{}", figure_md("Navigation study", "nav_study"));
    s += &ns::table(&sums);
    let _ = writeln!(s, "\n{}\n", ns::verdict(&sums, PAPER_ARRIVAL));
    s += "Why: the guiding field (docs/MODEL.md section 5) obeys Eqs. 1-4 over every cell, obstacle cells included, so it \
          is a smooth hill around the region that walls do not bend; both leaders climb the same hill. On open ground the \
          vector leader's sector sum of largest norm and the scalar leader's best-sector centroid point into the same \
          sector, so their paths coincide; where a concave obstacle (a U, a corner, a wall with a corridor) lies across the \
          straight line, the hill leads both into it, and what pulls a leader out is only the obstacle pheromone of the \
          cells it has sensed (`lambda_Th = -0.3`); the trapped counts above say how often that sufficed.\n\n";
    s
}

fn robustness(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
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
    for (i, st) in super::STRATEGIES.iter().enumerate() {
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
        ch.draw(&mut c, Rect::new(pi as i32 * 550, run_plots::HEAD, 550, 400));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_split_at_the_bounds() {
        assert_eq!(shares(&[1, 20, 50, 80, 81, 200], 20, 80), (1, 3, 2));
        assert_eq!(shares(&[], 20, 80), (0, 0, 0));
    }

    #[test]
    fn tables_and_percentages() {
        assert_eq!(table(&["a", "b"], &[vec!["1".into(), "2".into()]]), "| a | b |\n|---|---|\n| 1 | 2 |\n");
        assert_eq!(pct(1, 3), "33 %");
        assert_eq!(pct(0, 0), "–");
    }

    #[test]
    fn x_limit_rounds_up_and_caps() {
        assert_eq!(x_limit(185, 3000), 250.0);
        assert_eq!(x_limit(2900, 3000), 3000.0);
        assert_eq!(x_limit(0, 3000), 10.0);
    }
}
