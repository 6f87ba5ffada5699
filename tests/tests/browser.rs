//! The replay page `view.html` in a real browser: headless Chromium (Debian's `chromium`;
//! `.ci/run` installs it) takes screenshots of a run's page at a chosen step and layer
//! (`#step=N&layer=L&net=0|1`), and the tests read the canvas pixels: every UAV's marker is
//! where its cell maps to, in the colour of its mode, and switching the layer changes the
//! picture; a default run (no `--dump-fields`) shows its pheromones through time; a tile
//! killed by `kill-agent.sh` is marked on the map. Without Chromium these tests fail,
//! saying so: they never skip.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn orchestrator() -> Command {
    Command::new(common::exe("orchestrator"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarm-view-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The Chromium binary: `$CHROMIUM`, else `chromium` or `chromium-browser` on the PATH.
fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return PathBuf::from(p);
    }
    for name in ["chromium", "chromium-browser"] {
        for dir in std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()) {
            let p = dir.join(name);
            if p.is_file() {
                return p;
            }
        }
    }
    panic!(
        "no Chromium found (looked for $CHROMIUM, chromium and chromium-browser on the PATH): install Debian's `chromium` (.ci/run does)"
    );
}

/// Kills its browser on drop, also when the test fails, and removes the profile folder.
struct Browser {
    child: Option<Child>,
    profile: PathBuf,
}

impl Drop for Browser {
    fn drop(&mut self) {
        if let Some(c) = &mut self.child {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// A full-window screenshot of `url` (1200x800 CSS pixels at scale 1).
fn screenshot(url: &str, out: &Path) {
    let profile = out.with_extension("profile");
    let browser = chromium();
    let mut cmd = Command::new(&browser);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        "--window-size=1200,800",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .arg(format!("--screenshot={}", out.display()))
    .arg(url)
    .stdin(Stdio::null())
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    let _ = std::fs::remove_file(out);
    let child = cmd.spawn().unwrap_or_else(|e| panic!("starting chromium {} (from $CHROMIUM or the PATH): {e}", browser.display()));
    let mut b = Browser { child: Some(child), profile };
    let end = Instant::now() + Duration::from_secs(90);
    let st = loop {
        if let Some(st) = b.child.as_mut().unwrap().try_wait().unwrap() {
            break st;
        }
        assert!(Instant::now() < end, "chromium did not finish a screenshot of {url} within 90 s");
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    if let Some(mut e) = b.child.as_mut().unwrap().stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    b.child = None;
    assert!(st.success() && out.exists(), "chromium failed on {url} ({st}):\n{err}");
}

/// Width, height and RGB pixels of a PNG (RGB or RGBA, 8 bit).
fn decode(p: &Path) -> (usize, usize, Vec<[u8; 3]>) {
    let bytes = std::fs::read(p).unwrap();
    let mut r = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        c => panic!("{}: unexpected colour type {c:?}", p.display()),
    };
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let px = buf[..info.buffer_size()].chunks(ch).map(|c| [c[0], c[1], c[2]]).collect();
    (info.width as usize, info.height as usize, px)
}

fn hex(s: &str) -> [u8; 3] {
    let v = u32::from_str_radix(s.trim_start_matches('#'), 16).unwrap();
    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
}

/// The page's mode colours (orchestrator/src/analysis/view/view.js, `MODE_COLOUR`).
fn mode_colour(m: &str) -> [u8; 3] {
    hex(match m {
        "info" => "#1f77b4",
        "random" => "#ff7f0e",
        "target" => "#d62728",
        "escape" => "#9467bd",
        "sweep" => "#2ca02c",
        "stay" => "#7f7f7f",
        other => panic!("mode {other} not expected in this run"),
    })
}

fn close(a: [u8; 3], b: [u8; 3]) -> bool {
    a.iter().zip(b).all(|(x, y)| (*x as i32 - y as i32).abs() <= 10)
}

/// `(uav, x, y, mode)` at `step`, read from trajectories.csv by this test itself.
fn cells_at(dir: &Path, step: u32) -> Vec<(u32, i32, i32, String)> {
    std::fs::read_to_string(dir.join("trajectories.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[0].parse::<u32>().unwrap() == step)
        .map(|f| (f[1].parse().unwrap(), f[2].parse().unwrap(), f[3].parse().unwrap(), f[5].to_string()))
        .collect()
}

#[test]
fn the_page_shows_the_uavs_where_their_cells_are_and_a_layer_changes_the_picture() {
    let d = tmp("browser");
    let o = orchestrator()
        .args(["run", "--in-process", "--quiet", "--scenario", "paper-50", "--steps", "90", "--dump-fields", "45", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "run failed: {}", String::from_utf8_lossy(&o.stderr));
    let page = d.join("view.html");
    let html = std::fs::read_to_string(&page).expect("orchestrator run writes view.html");
    for bad in ["http://", "https://", "<link", "src="] {
        assert!(!html.contains(bad), "view.html refers to something outside itself: `{bad}`");
    }
    // `orchestrator view` writes the same bytes again.
    let before = std::fs::read(&page).unwrap();
    std::fs::remove_file(&page).unwrap();
    let v = orchestrator().arg("view").arg(&d).output().unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    assert_eq!(std::fs::read(&page).unwrap(), before, "orchestrator view wrote other bytes than the run");

    let (w, h) = (50usize, 50usize);
    let s = (640 / w.max(h)).clamp(2, 16); // pixels per cell, as the page computes it
    let step = 45;
    let url = |layer: &str| format!("file://{}#step={step}&layer={layer}&trail=0", page.display());
    let (plain, path) = (d.join("none.png"), d.join("path.png"));
    screenshot(&url("none"), &plain);
    screenshot(&url("path"), &path);
    let (iw, ih, a) = decode(&plain);
    let (_, _, b) = decode(&path);
    assert!(iw >= w * s && ih >= h * s, "screenshot {iw}x{ih} smaller than the map");
    let at = |img: &[[u8; 3]], x: f64, y: f64| img[y as usize * iw + x as usize];
    let centre = |cx: i32, cy: i32| ((cx as f64 + 0.5) * s as f64, ((h as i32 - 1 - cy) as f64 + 0.5) * s as f64);

    // Every UAV that has no other within 2 cells: its marker's centre is in its mode colour,
    // in both pictures (markers are drawn over the layer).
    let uavs = cells_at(&d, step);
    assert_eq!(uavs.len(), 8);
    let mut checked = 0;
    for (k, x, y, m) in &uavs {
        if uavs.iter().any(|(j, x2, y2, _)| j != k && (x - x2).abs().max((y - y2).abs()) <= 2) {
            continue;
        }
        let (cx, cy) = centre(*x, *y);
        for img in [&a, &b] {
            let got = at(img, cx, cy);
            assert!(
                close(got, mode_colour(m)),
                "uav {k} at cell ({x}, {y}), mode {m}: pixel ({cx}, {cy}) is {got:?}, not {:?}",
                mode_colour(m)
            );
        }
        checked += 1;
    }
    assert!(checked >= 3, "only {checked} UAVs stood apart at step {step}");
    // ... and not where they started (the page shows step 45, not step 0).
    let starts = cells_at(&d, 0);
    let mut elsewhere = 0;
    for (k, x, y, _) in &starts {
        if uavs.iter().any(|(_, x2, y2, _)| (x - x2).abs().max((y - y2).abs()) <= 2) {
            continue;
        }
        let (cx, cy) = centre(*x, *y);
        let got = at(&a, cx, cy);
        assert!(
            !["info", "random", "target", "escape"].iter().any(|m| close(got, mode_colour(m))),
            "uav {k}: a marker at its start cell at step {step}"
        );
        elsewhere += 1;
    }
    assert!(elsewhere >= 1, "every UAV is still near its start");

    // The path layer paints the map: most map pixels change, and a free cell far from any UAV
    // is white without a layer.
    let changed = (0..h * s).flat_map(|y| (0..w * s).map(move |x| (x, y))).filter(|&(x, y)| a[y * iw + x] != b[y * iw + x]).count();
    assert!(changed > w * s * h * s / 2, "the path layer changed only {changed} of {} map pixels", w * s * h * s);
    let white = |img: &[[u8; 3]]| {
        (0..h * s).flat_map(|y| (0..w * s).map(move |x| (x, y))).filter(|&(x, y)| img[y * iw + x] == [255, 255, 255]).count()
    };
    let (wa, wb) = (white(&a), white(&b));
    assert!(wa > w * s * h * s / 2 && wb < w * s * h * s / 20, "white map pixels: {wa} without a layer, {wb} with the path layer");
    let _ = std::fs::remove_dir_all(&d);
}

/// The page's colour scale (view.js, `VIRIDIS`), sampled finely.
fn viridis() -> Vec<[u8; 3]> {
    const V: [[f64; 3]; 10] = [
        [68., 1., 84.],
        [72., 40., 120.],
        [62., 73., 137.],
        [49., 104., 142.],
        [38., 130., 142.],
        [31., 158., 137.],
        [53., 183., 121.],
        [109., 205., 89.],
        [180., 222., 44.],
        [253., 231., 37.],
    ];
    (0..=900)
        .map(|i| {
            let u = i as f64 / 100.0;
            let (k, f) = ((u.floor() as usize).min(8), u - u.floor().min(8.0));
            let c = |j: usize| V[k][j] + f * (V[k + 1][j] - V[k][j]);
            [c(0) as u8, c(1) as u8, c(2) as u8]
        })
        .collect()
}

/// How many of the map's pixels (`w` x `h` cells of `s` pixels) are of the colour scale.
fn scale_pixels(img: &[[u8; 3]], iw: usize, w: usize, h: usize, s: usize) -> usize {
    let scale = viridis();
    let near = |p: [u8; 3]| scale.iter().any(|c| c.iter().zip(p).all(|(a, b)| (*a as i32 - b as i32).abs() <= 6));
    (0..h * s).flat_map(|y| (0..w * s).map(move |x| (x, y))).filter(|&(x, y)| near(img[y * iw + x])).count()
}

/// Issue 34: a default run, without --dump-fields, records the page's field frames (every
/// 50 steps of paper-50's 3,000, listed in the page's `field-frames` block), and the layer
/// draws the frame at or before the slider's step: pixels of the colour scale on the map,
/// none before the first frame, and another picture later in the run.
#[test]
fn a_default_run_shows_its_pheromones_through_time() {
    let d = tmp("frames");
    let o = orchestrator().args(["run", "--in-process", "--quiet", "--scenario", "paper-50", "--out"]).arg(&d).output().unwrap();
    assert!(o.status.success(), "run failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(!d.join("fields").read_dir().unwrap().any(|_| true), "a default run dumps no exact fields");
    let page = d.join("view.html");
    let html = std::fs::read_to_string(&page).unwrap();
    let block = html.lines().find(|l| l.starts_with("<script id=\"field-frames\"")).expect("a field-frames block");
    let json = block.split_once('>').unwrap().1.trim_end_matches("</script>");
    let frames: serde_json::Value = serde_json::from_str(json).unwrap();
    let steps: Vec<u64> = frames["steps"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(steps, (1..=60).map(|k| 50 * k).collect::<Vec<u64>>());
    assert!(std::fs::metadata(&page).unwrap().len() < 8 << 20);

    let (w, h, s) = (50usize, 50usize, 12usize);
    let shot = |step: u32, layer: &str| {
        let p = d.join(format!("{layer}-{step}.png"));
        screenshot(&format!("file://{}#step={step}&layer={layer}&trail=0", page.display()), &p);
        decode(&p)
    };
    let (iw, _, early) = shot(40, "target");
    let (_, _, mid) = shot(1234, "target");
    let (_, _, path_a) = shot(60, "path");
    let (_, _, path_b) = shot(2990, "path");
    let map = w * s * h * s;
    let (n_early, n_mid) = (scale_pixels(&early, iw, w, h, s), scale_pixels(&mid, iw, w, h, s));
    assert!(n_early < map / 100, "step 40 is before the first frame, yet {n_early} map pixels are of the colour scale");
    assert!(n_mid > map * 3 / 5, "step 1234 shows the frame of step 1200, yet only {n_mid} of {map} map pixels are of the colour scale");
    let changed =
        (0..h * s).flat_map(|y| (0..w * s).map(move |x| (x, y))).filter(|&(x, y)| path_a[y * iw + x] != path_b[y * iw + x]).count();
    assert!(changed > map / 10, "the path layer at steps 60 and 2990 differs in only {changed} of {map} pixels");
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 34: the network layer marks a tile that `launch-scripts/kill-agent.sh` killed: at a
/// step just after its death the tile is tinted red on the map, before it and elsewhere not.
#[test]
fn the_network_layer_marks_a_tile_killed_by_kill_agent() {
    let d = tmp("netkill");
    let run = common::run_name("netkill");
    let mut g = common::start_run(&run, &["--scenario", "paper-50", "--tiles", "2x2", "--steps", "20000"], &d);
    let t = Instant::now();
    while common::recorded(&d) < 500 {
        assert!(t.elapsed() < Duration::from_secs(60), "the run recorded no 500 steps in 60 s");
        std::thread::sleep(Duration::from_millis(10));
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch-scripts/kill-agent.sh");
    let k = Command::new("bash").arg(&script).arg(&d).args(["place", "1,0"]).env("SWARM_BIN", common::bin_dir()).output().unwrap();
    assert!(k.status.success(), "kill-agent.sh failed: {}", String::from_utf8_lossy(&k.stderr));
    let st = common::wait_run(&mut g, &d, Duration::from_secs(300), "the run with a killed tile");
    assert!(st.success(), "the run did not recover from the kill: {st}");
    let died = common::fault_events(&d)
        .iter()
        .find(|e| e["event"] == "agent_died" && e["agent"] == "place 1_0")
        .and_then(|e| e["step"].as_u64())
        .expect("an agent_died event of place 1_0");
    let page = d.join("view.html");
    let (w, h, s) = (50usize, 50usize, 12usize);
    let shot = |step: u64| {
        let p = d.join(format!("net-{step}.png"));
        screenshot(&format!("file://{}#step={step}&layer=none&net=1&trail=0", page.display()), &p);
        decode(&p)
    };
    // tile 1_0 holds cells x 25..50, y 0..25: the lower right quarter of the map
    let reddish = |img: &[[u8; 3]], iw: usize, (x0, y0): (usize, usize)| {
        let px = (0..25 * s).flat_map(|y| (0..25 * s).map(move |x| (x0 + x, y0 + y)));
        px.filter(|&(x, y)| {
            let [r, g, b] = img[y * iw + x];
            r as i32 > g as i32 + 40 && r as i32 > b as i32 + 40
        })
        .count()
    };
    let quarter = 25 * s * 25 * s;
    let (iw, ih, after) = shot(died + 2);
    assert!(iw >= w * s && ih >= h * s);
    let (_, _, before) = shot(died.saturating_sub(60).max(1));
    let killed = (25 * s, 25 * s);
    let (n_after, n_before, n_other) = (reddish(&after, iw, killed), reddish(&before, iw, killed), reddish(&after, iw, (0, 25 * s)));
    assert!(n_after > quarter * 3 / 5, "after the kill at step {died}, only {n_after} of {quarter} pixels of tile 1_0 are red");
    assert!(n_before < quarter / 20, "before the kill at step {died}, {n_before} pixels of tile 1_0 are red");
    assert!(n_other < quarter / 20, "tile 0_0 has {n_other} red pixels after another tile's kill");
    drop(g);
    assert!(common::leftover_shm(&run).is_empty(), "iceoryx2 files left: {:?}", common::leftover_shm(&run));
    let _ = std::fs::remove_dir_all(&d);
}
