//! Figs. 4-6, the search: targets found, the revisit response, and global coverage beside
//! the exhaustive search.

use super::common::{band_series, canvas, figure_md, map_label, pct, table, x_limit, Figures, NOT_RUN};
use crate::analysis::plot::{colour, Axis, Chart, Guide, Legend, Series};
use crate::analysis::report::stats::{self, band, frac, median_range, spread};
use crate::analysis::report::{Experiments, Group, MAPS, PAPER_ALL_FOUND_50, PAPER_REVISIT_50};
use std::fmt::Write;

pub(super) fn fig4(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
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

pub(super) fn fig5(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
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
pub(super) fn steps_to(g: &Group, level: f64) -> String {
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

pub(super) fn fig6(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_split_at_the_bounds() {
        assert_eq!(shares(&[1, 20, 50, 80, 81, 200], 20, 80), (1, 3, 2));
        assert_eq!(shares(&[], 20, 80), (0, 0, 0));
    }
}
