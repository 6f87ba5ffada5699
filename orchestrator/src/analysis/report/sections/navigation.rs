//! Figs. 9-10, navigation: the leader's arrival with vector and with scalar pheromones, and
//! the navigation study over families of maps.

use super::common::{figure_md, table, Figures, NOT_RUN};
use crate::analysis::plot::map;
use crate::analysis::plot::{colour, size, Align, Canvas, Rect};
use crate::analysis::report::stats::{self, median_range, spread, Spread};
use crate::analysis::report::{Experiments, LEADERS, PAPER_ARRIVAL};
use crate::analysis::run_plots;
use std::fmt::Write;

pub(super) fn nav(e: &Experiments, figs: &mut Figures, claims: &mut Vec<Vec<String>>) -> String {
    let mut s = String::from("## Figs. 9 and 10: navigation with vector and with scalar pheromones\n\n");
    let [v, sc] = &e.nav;
    if v.is_none() && sc.is_none() {
        let _ = writeln!(s, "{NOT_RUN}no `{}/vector/` or `{}/scalar/` runs.\n", crate::analysis::report::NAV, crate::analysis::report::NAV);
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
    let title = |p: &crate::analysis::report::NavPicture| {
        let when = p.arrival.map_or(format!("never arrived, steps 0-{}", p.steps), |a| format!("leader arrives at step {a}"));
        format!("{} pheromones: {when}", p.leader)
    };
    let upto = |p: &crate::analysis::report::NavPicture| p.arrival.unwrap_or(p.steps);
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

pub(super) fn nav_study(e: &Experiments, figs: &mut Figures) -> String {
    use crate::analysis::nav_study as ns;
    let mut s = String::from("## Where vector pheromones beat scalar ones: the navigation study\n\n");
    let Some(rows) = &e.nav_study else {
        let _ = writeln!(
            s,
            "{NOT_RUN}no `{}/study.csv` (`orchestrator nav-study --out DIR/{}`).\n",
            crate::analysis::report::NAV_STUDY,
            crate::analysis::report::NAV_STUDY
        );
        return s;
    };
    let sums = ns::summarise(rows);
    let seeds = sums.iter().map(|k| k.modes[0].runs).max().unwrap_or(0);
    let kinds = sums.iter().map(|k| k.kind.as_str()).collect::<std::collections::BTreeSet<_>>().len();
    let models: Vec<&str> = ns::MODELS.iter().copied().filter(|m| sums.iter().any(|k| k.model == *m)).collect();
    let _ = writeln!(
        s,
        "`orchestrator nav-study`: nav-100's leader, followers and guiding field on {kinds} map kinds drawn from each seed ({seeds} seeds each, \
         in-process), the region's centre 70 cells from the start, under {} reading(s) of Section 5 ({}; docs/MODEL.md, \"Grounded \
         navigation\"). Arrived = the leader reached the region's centre within the step limit; path / line = its path length over the \
         straight line from its start to the centre; followers in = the share of followers in the region {} steps after the arrival \
         (median, and the runs where it reached {:.0} %), over the runs that arrived.\n",
        models.len(),
        models.join(", "),
        ns::FOLLOW_UP,
        100.0 * ns::FLOCK_TARGET
    );
    figs.push(("nav_study".into(), ns::figure(rows, "Navigation study: vector against scalar pheromones, printed and grounded")));
    let _ = writeln!(s, "{}", figure_md("Navigation study", "nav_study"));
    s += &ns::table(&sums);
    for m in &models {
        let _ = writeln!(s, "\n**{m}.** {}", ns::verdict(&ns::of_model(&sums, m), PAPER_ARRIVAL));
    }
    let _ = writeln!(s, "\n{}\n", ns::ingredients(&sums));
    if let Some(ex) = &e.nav_example {
        figs.push(("nav_example".into(), ns::example_figure(ex)));
        let _ = writeln!(
            s,
            "{}\n\nThe example: `{}` seed {}, the vector leader under each reading, over the log10 of the guiding field at the start.\n",
            figure_md("The example map under both readings", "nav_example"),
            ex.kind,
            ex.seed
        );
    }
    s += &why(&sums);
    s
}

/// Why, in numbers: what the printed field does on the maps that trap, and what the grounded
/// reading changes there.
fn why(sums: &[crate::analysis::nav_study::KindSummary]) -> String {
    use crate::analysis::nav_study as ns;
    let traps = ["u-shape", "pocket", "corridor"];
    let (_, pa, pn) = ns::on_kinds(sums, "printed", &traps);
    let (gk, ga, gn) = ns::on_kinds(sums, "grounded", &traps);
    let mut s = String::from("Why: ");
    if pn > 0 {
        let _ = write!(
            s,
            "the printed guiding field obeys Eqs. 1-4 over every cell, obstacle cells included, so it is a hill around the region that \
             walls do not bend; both leaders climb the same hill into whatever lies across the straight line (on u-shape, pocket and \
             corridor maps {pa} of {pn} flights arrived). "
        );
    }
    if gn > 0 {
        let _ = write!(
            s,
            "Among free cells only the field flows around walls, and a field built that way has no local maximum away from the region \
             (MODEL-NOTES), so climbing it leads out of a pocket: on the same maps {ga} of {gn} grounded flights arrived. "
        );
        let gains: Vec<String> =
            gk.iter().filter_map(|k| k.median_gain.map(|g| format!("{} {:+.1} steps ({} seeds)", k.kind, g, k.both))).collect();
        let (vf, sf, seeds) = gk.iter().fold((0, 0, 0), |(v, c, n), k| (v + k.vector_first, c + k.scalar_first, n + k.modes[0].runs));
        if !gains.is_empty() {
            let _ = write!(
                s,
                "Vector against scalar on the same grounded maps: scalar minus vector arrival step (median, where both arrive) {}; \
                 the vector leader first on {vf} of {seeds} seeds, the scalar leader on {sf}, the rest tied. Once the field bends \
                 around the walls both leaders read the same smooth hill: Eq. 15 flies along the sector sum of largest norm, the \
                 scalar leader toward the best sector's centroid, and both choose the sector that holds the gradient, so their \
                 paths stay within a step or two of each other; the paper's 35-step gap does not come from the walls either. ",
                gains.join(", ")
            );
        }
    }
    s.push_str("\n\n");
    s
}
