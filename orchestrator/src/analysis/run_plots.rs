//! The pictures of one run folder, `plots/`: drawn from the folder's files alone, at the end
//! of every `orchestrator run` and again by `orchestrator plot RUN_DIR`.
//!
//! | file | content |
//! |---|---|
//! | `targets_found` | targets found (first visits) against step |
//! | `coverage` | global coverage against step |
//! | `revisits` | the response of each revisit, in order |
//! | `paths` | every UAV's path over the map, obstacles, targets (and a target region) |
//! | `paths_step_NNNNNN` | the paths up to each dumped step |
//! | `fields_step_NNNNNN` | target, obstacle and path pheromone and their Eq. (9) sum at each dumped step |
//! | `guiding_field_step_NNNNNN` | navigation runs: the target region's guiding field (log10) at each dumped step |
//!
//! Each is written twice, `NAME.png` (raster, twice the logical size) and `NAME.svg` (vector).
//!
//! Only model output is read (see [`crate::analysis::folder`]), so equivalent runs get identical files.

use crate::analysis::folder::{self, FolderError, Trajectories, World};
use crate::analysis::plot::font;
use crate::analysis::plot::map::{self, MapLayer};
use crate::analysis::plot::{colour, size, Align, Axis, Canvas, Chart, Legend, Rect, SaveError, Series};
use std::path::{Path, PathBuf};

/// Why the plots of a run could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The run folder is missing a file or holds a malformed one (bad input).
    #[error(transparent)]
    Folder(#[from] FolderError),
    #[error("writing {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Save(#[from] SaveError),
}

/// Save `c` as `dir/stem.png` and `dir/stem.svg`; returns both paths.
pub fn save(c: &Canvas, dir: &Path, stem: &str) -> Result<[PathBuf; 2], PlotError> {
    Ok(c.save(dir, stem)?)
}

fn title(world: &World, what: &str) -> String {
    match (&world.scenario, world.seed) {
        (Some(s), Some(seed)) => format!("{s} seed {seed}: {what}"),
        _ => what.to_string(),
    }
}

/// Draw every plot of run folder `dir` into `dir/plots/` (replacing what was there) and
/// return the files written, in order.
pub fn write_run_plots(dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let world = folder::read_world(dir)?;
    let metrics = folder::read_metrics(dir)?;
    let traj = folder::read_trajectories(dir, &world)?;
    let events = folder::read_events(dir)?;
    let dumps = folder::field_steps(dir)?;
    let lambdas = if dumps.is_empty() { None } else { Some(folder::read_lambdas(dir)?) };
    let fields = dumps.iter().map(|&s| folder::read_fields(dir, s, world.width, world.height)).collect::<Result<Vec<_>, _>>()?;

    let out = dir.join("plots");
    if out.exists() {
        std::fs::remove_dir_all(&out).map_err(|e| PlotError::Write { path: out.clone(), source: e })?;
    }
    std::fs::create_dir_all(&out).map_err(|e| PlotError::Write { path: out.clone(), source: e })?;
    let mut written = Vec::new();
    let last = metrics.last().map_or(traj.last_step(), |m| m.step);

    let mut found = vec![(0.0, 0.0)];
    found.extend(metrics.iter().map(|m| (m.step as f64, m.targets_found as f64)));
    let mut ch = Chart::new(
        title(&world, "targets found"),
        Axis::new("step").range(0.0, last.max(1) as f64),
        Axis::new("targets found").range(0.0, world.targets.len().max(1) as f64),
    );
    ch.legend = Legend::Hidden;
    ch.add(Series::steps("", colour::series(0), found));
    written.extend(save(&chart_canvas(&ch), &out, "targets_found")?);

    let mut ch = Chart::new(
        title(&world, "global coverage"),
        Axis::new("step").range(0.0, last.max(1) as f64),
        Axis::new("coverage").range(0.0, 1.0),
    );
    ch.legend = Legend::Hidden;
    ch.add(Series::line("", colour::series(2), metrics.iter().map(|m| (m.step as f64, m.coverage)).collect()));
    written.extend(save(&chart_canvas(&ch), &out, "coverage")?);

    let pts: Vec<(f64, f64)> = events.revisits.iter().enumerate().map(|(i, r)| ((i + 1) as f64, r.2 as f64)).collect();
    let mut ch = Chart::new(title(&world, "revisit responses"), Axis::new("revisit (in order)"), Axis::new("response (steps)"));
    ch.legend = Legend::Hidden;
    if pts.is_empty() {
        ch.x.range = Some((0.0, 1.0));
        ch.y.range = Some((0.0, 1.0));
        ch.note = Some("no revisits in this run".into());
    } else {
        ch.y.range = Some((0.0, pts.iter().map(|p| p.1).fold(1.0, f64::max)));
        ch.add(Series::line("", colour::lighten(colour::series(3), 0.5), pts.clone()).with_width(1.0));
        ch.add(Series::points("", colour::series(3), pts, 3.0));
    }
    written.extend(save(&chart_canvas(&ch), &out, "revisits")?);

    let layer = world.layer();
    written.extend(save(&paths_canvas(&layer, &traj, last, &title(&world, &format!("paths, steps 0-{last}"))).0, &out, "paths")?);
    for f in &fields {
        let t = title(&world, &format!("paths, steps 0-{}", f.step));
        written.extend(save(&paths_canvas(&layer, &traj, f.step, &t).0, &out, &format!("paths_step_{:06}", f.step))?);
    }
    for f in &fields {
        let l = lambdas.expect("read when there are fields");
        // four panels, each exactly the map's shape plus its ticks and colour bar
        let cell = map::cell_for(world.width, world.height, 300);
        let (pw, ph) = map::panel_size(world.width, world.height, cell, true, map::BAR);
        let mut c = Canvas::new(2 * pw as u32, (HEAD + 2 * ph) as u32);
        let head = title(&world, &format!("pheromones at step {}", f.step));
        c.text(pw as f64, 8.0, &head, size::TITLE, colour::TEXT, Align::Centre);
        let sum = f.weighted(l);
        let eq9 = eq9_title(l);
        let panels =
            [("target pheromone τ", &f.target), ("obstacle pheromone ε", &f.obstacle), ("path pheromone σ", &f.path), (eq9.as_str(), &sum)];
        for (i, (name, values)) in panels.iter().enumerate() {
            map::heatmap(&mut c, panel(i, pw, ph), name, &layer, values);
        }
        written.extend(save(&c, &out, &format!("fields_step_{:06}", f.step))?);
        // navigation: the region's guiding field, on a log scale (it spans many decades)
        if let Some(nav) = folder::read_nav_field(dir, f.step, world.width, world.height)? {
            let logv: Vec<f64> = nav.iter().map(|v| v.max(1e-12).log10()).collect();
            let mut c = Canvas::new(pw as u32, (HEAD + ph) as u32);
            let head = title(&world, &format!("guiding field at step {}", f.step));
            c.text(pw as f64 / 2.0, 8.0, &head, size::LABEL, colour::TEXT, Align::Centre);
            map::heatmap(&mut c, panel(0, pw, ph), "log10 guiding field", &layer, &logv);
            written.extend(save(&c, &out, &format!("guiding_field_step_{:06}", f.step))?);
        }
    }
    Ok(written)
}

/// "Eq. 9: 1·τ - 0.3·ε + 0.3·σ" for the weights `l`.
pub fn eq9_title(l: folder::Lambdas) -> String {
    let term = |w: f64, sym: char, first: bool| {
        let sign = if w < 0.0 {
            "- "
        } else if first {
            ""
        } else {
            "+ "
        };
        format!("{sign}{}·{sym}", w.abs())
    };
    format!("Eq. 9: {} {} {}", term(l.ta, 'τ', true), term(l.th, 'ε', false), term(l.tr, 'σ', false))
}

/// The height of a figure's heading line.
pub const HEAD: i32 = 30;

/// Panel `i` of a 2x2 grid of `w x h` panels below a heading.
pub fn panel(i: usize, w: i32, h: i32) -> Rect {
    Rect::new((i % 2) as i32 * w, HEAD + (i / 2) as i32 * h, w, h)
}

/// The size of a one-chart figure.
pub const CHART: (u32, u32) = (640, 400);

fn chart_canvas(ch: &Chart) -> Canvas {
    let mut c = Canvas::new(CHART.0, CHART.1);
    let r = c.rect();
    c.chart(r, ch);
    c
}

/// The map with every UAV's path up to `step`; a navigation leader (mode `leader`) in black
/// and wider. Also returns where the map is.
pub fn paths_canvas(layer: &MapLayer, traj: &Trajectories, step: u32, heading: &str) -> (Canvas, map::MapFrame) {
    // the map at a whole number of pixels a cell, about 560 on its longer side
    let cell = map::cell_for(layer.width, layer.height, 560);
    let (pw, ph) = map::panel_size(layer.width, layer.height, cell, true, 0);
    // the UAV legend in columns beside the map, as many rows as the map is tall
    const ROW: i32 = 17;
    let n = traj.paths.len().min(64) as i32;
    let rows = ((ph - 40) / ROW).max(1);
    let cols = ((n + rows - 1) / rows).max(1);
    let col_w = 24 + font::text_width("00 leader", size::TICK).ceil() as i32 + 10;
    let h = ph.max(40 + rows.min(n.max(1)) * ROW + 8);
    let mut c = Canvas::new((pw + cols * col_w + 8) as u32, h as u32);
    let f = draw_paths(&mut c, Rect::new(0, 0, pw, ph), layer, traj, step, heading);
    let x0 = pw;
    c.text(x0 as f64, (f.top - 2) as f64, "UAV", size::LABEL, colour::TEXT, Align::Left);
    for k in 0..n {
        let (x, y) = (x0 + (k / rows) * col_w, f.top + 20 + ROW * (k % rows));
        let col = uav_colour(traj, k as usize);
        c.fill_rect(Rect::new(x, y + 3, 16, 9), col);
        let lead = if traj.ever(k as usize, "leader") { " leader" } else { "" };
        c.text_middle((x + 22) as f64, (y + 7) as f64, &format!("{k}{lead}"), size::TICK, colour::TEXT, Align::Left);
    }
    (c, f)
}

fn uav_colour(traj: &Trajectories, k: usize) -> crate::analysis::plot::Rgb {
    if traj.ever(k, "leader") {
        crate::analysis::plot::style::BLACK
    } else {
        colour::series(k)
    }
}

/// Draw the map in `area` and the paths up to `step` over it; returns the map frame.
pub fn draw_paths(c: &mut Canvas, area: Rect, layer: &MapLayer, traj: &Trajectories, step: u32, heading: &str) -> map::MapFrame {
    let f = map::frame(c, area, heading, layer.width, layer.height, 0);
    map::draw_cells(c, &f, layer);
    let width = (f.cell as f64 * 0.3).clamp(1.0, 3.0);
    for k in 0..traj.paths.len() {
        let leader = traj.ever(k, "leader");
        let pts = traj.upto(k, step);
        map::path(c, &f, &pts, uav_colour(traj, k), if leader { width * 1.8 } else { width }, if leader { 0.95 } else { 0.6 });
    }
    map::draw_marks(c, &f, layer, colour::TARGET, true);
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-made navigation run folder: continuous positions, a leader, a target region.
    fn nav_folder(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarm-run-plots-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let world = r#"{"width": 40, "height": 30, "obstacles": [[10, 10], [11, 10]], "targets": [{"id": 0, "x": 30, "y": 20}],
            "target_region": {"x": 25, "y": 15, "w": 10, "h": 10, "centre": [30, 20]}, "scenario": "nav-test", "seed": 3}"#;
        std::fs::write(d.join("world.json"), world).unwrap();
        let mut traj = String::from("step,uav,x,y,heading,mode\n0,0,2,2,N,start\n0,1,3,1,N,start\n");
        for t in 1..=20 {
            let s = t as f64;
            traj +=
                &format!("{t},0,{},{},NE,leader\n{t},1,{},{},NE,follower\n", 2.0 + 1.4 * s, 2.0 + 0.9 * s, 3.0 + 1.3 * s, 1.0 + 0.85 * s);
        }
        std::fs::write(d.join("trajectories.csv"), traj).unwrap();
        let metrics: String = std::iter::once("step,targets_found,coverage,covered_cells,revisits\n".to_string())
            .chain((1..=20).map(|t| format!("{t},0,{},0,0\n", t as f64 / 40.0)))
            .collect();
        std::fs::write(d.join("metrics.csv"), metrics).unwrap();
        std::fs::write(d.join("events.jsonl"), "{\"step\":20,\"event\":\"leader_arrived\",\"uav\":0}\n").unwrap();
        d
    }

    #[test]
    fn a_navigation_folder_gets_its_region_and_leader_drawn() {
        let d = nav_folder("region");
        let files = write_run_plots(&d).unwrap();
        let names: Vec<String> = files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert_eq!(
            names,
            [
                "targets_found.png",
                "targets_found.svg",
                "coverage.png",
                "coverage.svg",
                "revisits.png",
                "revisits.svg",
                "paths.png",
                "paths.svg"
            ]
        );
        // redraw the map and look at the region's outline and the leader's path
        let world = folder::read_world(&d).unwrap();
        let traj = folder::read_trajectories(&d, &world).unwrap();
        assert!(traj.ever(0, "leader"));
        let (c, f) = paths_canvas(&world.layer(), &traj, 20, "t");
        let c = c.raster().unwrap();
        let (x, _) = f.point(24.5, 20.0);
        let (_, y) = f.point(24.5, 17.0);
        assert_eq!(c.get(x.round() as i32, y as i32), Some(colour::REGION), "left edge of the region");
        let (lx, ly) = f.point(2.0 + 1.4 * 10.0, 2.0 + 0.9 * 10.0);
        let p = c.get(lx as i32, ly as i32).unwrap();
        assert!(p.iter().all(|&v| v < 40), "the leader's path is black, not {p:?}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_dumped_guiding_field_gets_its_own_heatmap() {
        let d = nav_folder("guiding");
        std::fs::write(d.join("scenario.toml"), "lambda_ta = 1.0\nlambda_th = -0.3\nlambda_tr = 0.3\n").unwrap();
        let (mut f, mut n) = (String::from("x,y,target,obstacle,path\n"), String::from("x,y,nav\n"));
        for y in 0..30 {
            for x in 0..40 {
                f += &format!("{x},{y},0,0,2\n");
                n += &format!("{x},{y},{}\n", 10f64.powi(x / 10));
            }
        }
        std::fs::create_dir_all(d.join("fields")).unwrap();
        std::fs::create_dir_all(d.join("fields-nav")).unwrap();
        std::fs::write(d.join("fields/step_000010.csv"), f).unwrap();
        std::fs::write(d.join("fields-nav/step_000010.csv"), &n).unwrap();
        let files = write_run_plots(&d).unwrap();
        assert!(files.iter().any(|p| p.ends_with("guiding_field_step_000010.png")), "{files:?}");
        assert!(files.iter().any(|p| p.ends_with("guiding_field_step_000010.svg")), "{files:?}");
        // a malformed guiding field is an error naming the file and the line
        std::fs::write(d.join("fields-nav/step_000010.csv"), n.replace("0,0,1\n", "0,0,x\n")).unwrap();
        let e = write_run_plots(&d).unwrap_err().to_string();
        assert!(e.contains("fields-nav/step_000010.csv") && e.contains(":2"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_map_larger_than_the_picture_still_fits() {
        let layer = MapLayer { width: 900, height: 300, obstacles: vec![false; 900 * 300], targets: vec![(0, 899, 299)], region: None };
        let traj = Trajectories { paths: vec![vec![folder::PathPoint { step: 0, x: 0.0, y: 0.0, mode: 0 }]], modes: vec!["start".into()] };
        let (c, f) = paths_canvas(&layer, &traj, 0, "big");
        assert!(f.cell >= 1);
        let r = f.rect();
        assert!(
            r.x >= 0 && r.y >= 0 && r.right() <= c.width() as i32 && r.bottom() <= c.height() as i32,
            "{r:?} in {}x{}",
            c.width(),
            c.height()
        );
    }

    #[test]
    fn eq9_title_shows_the_signs() {
        assert_eq!(eq9_title(folder::Lambdas { ta: 1.0, th: -0.3, tr: 0.3 }), "Eq. 9: 1·τ - 0.3·ε + 0.3·σ");
    }
}
