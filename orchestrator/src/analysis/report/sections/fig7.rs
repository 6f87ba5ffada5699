//! Fig. 7: the paths and pheromones of one 50x50 run.

use super::common::{figure_md, table, Figures, NOT_RUN};
use crate::analysis::plot::map;
use crate::analysis::plot::{colour, size, Align, Canvas, Rect};
use crate::analysis::report::{Experiments, PAPER_ALL_FOUND_50, PAPER_FIG7C};
use crate::analysis::run_plots;
use std::fmt::Write;

pub(super) fn fig7(e: &Experiments, figs: &mut Figures) -> String {
    let mut s = String::from("## Fig. 7: paths and pheromones of one 50x50 run\n\n");
    let Some(f) = &e.fig7 else {
        let _ = writeln!(s, "{NOT_RUN}no `fig7/` run.\n");
        return s;
    };
    let (a, b) = crate::analysis::report::fig7_steps_of(&f.run.summary, &f.events);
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
    let on = b.map(|b| crate::analysis::report::signals_on(&f.events, b));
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
