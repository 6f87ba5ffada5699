//! `orchestrator run` draws plots/ and `orchestrator plot RUN_DIR` redraws the same bytes.

use std::path::{Path, PathBuf};
use std::process::Command;

fn orchestrator() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orchestrator"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarm-plot-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run_small(out: &Path) {
    let o = orchestrator()
        .args(["run", "--in-process", "--quiet", "--scenario", "paper-50", "--steps", "120", "--dump-fields", "60,120", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "run failed: {}", String::from_utf8_lossy(&o.stderr));
}

/// Width, height and pixels of a PNG file; panics if it is not a valid 8-bit RGB PNG.
fn decode(p: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(p).unwrap();
    let mut r = png::Decoder::new(bytes.as_slice()).read_info().unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight), "{}", p.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn plot_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("plots"))
        .unwrap()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

#[test]
fn a_run_writes_valid_pngs_and_plot_redraws_them_identically() {
    let d = tmp("redraw");
    run_small(&d);
    let names: Vec<String> = plot_files(&d).into_iter().map(|f| f.0).collect();
    let stems = [
        "coverage",
        "fields_step_000060",
        "fields_step_000120",
        "paths",
        "paths_step_000060",
        "paths_step_000120",
        "revisits",
        "targets_found",
    ];
    let want: Vec<String> = stems.iter().flat_map(|s| [format!("{s}.png"), format!("{s}.svg")]).collect();
    assert_eq!(names, want);
    for n in stems {
        let (w, h, px) = decode(&d.join("plots").join(format!("{n}.png")));
        assert!(w >= 800 && h >= 500, "{n} is {w}x{h}");
        // a picture, not a blank page: several distinct colours, and anti-aliased text
        let mut colours: Vec<&[u8]> = px.chunks(3).collect();
        colours.sort_unstable();
        colours.dedup();
        assert!(colours.len() >= 20, "{n} has only {} colours", colours.len());
        // the SVG: a document of half the PNG's size with real text in it
        let svg = std::fs::read_to_string(d.join("plots").join(format!("{n}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{n}.svg is not an SVG document");
        assert!(svg.contains(&format!(r#"width="{}""#, w / 2)) && svg.contains(&format!(r#"height="{}""#, h / 2)), "{n}.svg size");
        assert!(svg.contains("<text") && svg.contains("paper-50"), "{n}.svg has no title text");
    }
    // the fields figure of this 50x50 map is square-ish: its panels follow the map, no empty half
    let (w, h, _) = decode(&d.join("plots/fields_step_000060.png"));
    assert!((h as f64) < 1.2 * w as f64 && (h as f64) > 0.8 * w as f64, "fields figure {w}x{h}");
    let before = plot_files(&d);
    std::fs::write(d.join("plots/stale.png"), b"old").unwrap();
    let o = orchestrator().arg("plot").arg(&d).output().unwrap();
    assert!(o.status.success(), "plot failed: {}", String::from_utf8_lossy(&o.stderr));
    let after = plot_files(&d);
    let differ: Vec<&String> = before.iter().zip(&after).filter(|(a, b)| a != b).map(|(a, _)| &a.0).collect();
    assert!(before.len() == after.len() && differ.is_empty(), "plot drew different bytes than the run (or left stale.png): {differ:?}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn plot_names_the_missing_or_malformed_file_and_exits_2() {
    let o = orchestrator().args(["plot", "/nonexistent/run"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/run"));

    let d = tmp("bad");
    run_small(&d);
    let t = d.join("trajectories.csv");
    let mut lines: Vec<String> = std::fs::read_to_string(&t).unwrap().lines().map(str::to_string).collect();
    lines[4] = "1,3,twelve,2,N,info".into();
    std::fs::write(&t, lines.join("\n") + "\n").unwrap();
    let o = orchestrator().arg("plot").arg(&d).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("trajectories.csv:5") && err.contains("twelve"), "{err}");

    std::fs::remove_file(d.join("metrics.csv")).unwrap();
    let o = orchestrator().arg("plot").arg(&d).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("metrics.csv"));
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 11, item 9: `plot`, `view` and `report` take a folder without `complete.json` (a
/// run interrupted or still going) for incomplete, say so and exit 2.
#[test]
fn readers_refuse_an_incomplete_folder() {
    let d = tmp("incomplete");
    run_small(&d);
    assert!(d.join("complete.json").exists());
    std::fs::remove_file(d.join("complete.json")).unwrap();
    for cmd in ["plot", "fig7-steps"] {
        let o = orchestrator().arg(cmd).arg(&d).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert!(err.contains("incomplete run folder") && err.contains("complete.json"), "{cmd}: {err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 34: `view` of an interrupted run's folder (no summary.json, no complete.json, the
/// last line of trajectories.csv cut short, half a field frame) writes a page that says it is
/// incomplete and shows what was recorded; the folder stays unmarked.
#[test]
fn view_of_an_interrupted_folder_marks_the_page_incomplete() {
    let d = tmp("interrupted");
    run_small(&d);
    for f in ["complete.json", "summary.json", "view.html"] {
        std::fs::remove_file(d.join(f)).unwrap();
    }
    // an interrupted run writes whole lines: drop the steps after 90
    let keep = |name: &str, col: usize| {
        let text = std::fs::read_to_string(d.join(name)).unwrap();
        let kept: Vec<&str> =
            text.lines().filter(|l| l.split(',').nth(col).and_then(|s| s.parse::<u32>().ok()).is_none_or(|s| s <= 90)).collect();
        std::fs::write(d.join(name), kept.join("\n") + "\n").unwrap();
    };
    keep("trajectories.csv", 0);
    keep("metrics.csv", 0);
    let mut frames = std::fs::read(d.join("field-frames.bin")).unwrap();
    frames.truncate(frames.len() - 100);
    std::fs::write(d.join("field-frames.bin"), &frames).unwrap();
    let o = orchestrator().arg("view").arg(&d).output().unwrap();
    assert!(o.status.success(), "view of an interrupted folder failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("incomplete"), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(!d.join("complete.json").exists(), "view marked an interrupted folder complete");
    let html = std::fs::read_to_string(d.join("view.html")).unwrap();
    let data = html.lines().find(|l| l.starts_with("<script id=\"run-data\"")).unwrap();
    let data: serde_json::Value = serde_json::from_str(data.split_once('>').unwrap().1.trim_end_matches("</script>")).unwrap();
    assert_eq!(data["incomplete"], true);
    assert_eq!(data["last"], 90);
    let notes = data["notes"].to_string();
    assert!(notes.contains("stopped after step 90") && notes.contains("cut short"), "{notes}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 11, item 9: values no run writes are rejected with the file and the line.
#[test]
fn plot_rejects_impossible_values() {
    let d = tmp("impossible");
    run_small(&d);
    let t = d.join("trajectories.csv");
    let good = std::fs::read_to_string(&t).unwrap();
    for (row, want) in [("1,99,1,1,N,info", "uav 99"), ("1,3,100000,-7,N,info", "(100000, -7)"), ("1,3,1,1,ZZ,info", "`ZZ`")] {
        let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
        lines[4] = row.into();
        std::fs::write(&t, lines.join("\n") + "\n").unwrap();
        let o = orchestrator().arg("plot").arg(&d).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{row}: {err}");
        assert!(err.contains("trajectories.csv:5") && err.contains(want), "{row}: {err}");
        assert!(d.join("complete.json").exists(), "a rejected plot leaves the folder as it was");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 34: the page's field frame of a dumped step is the exact dump quantized: every cell
/// of every layer within half a code of its `fields/` value.
#[test]
fn a_field_frame_is_the_exact_fields_to_half_a_code() {
    let d = tmp("frames");
    run_small(&d);
    let f = orchestrator::frames::read(&d, 50, 50).unwrap().expect("a default run records frames");
    assert_eq!(f.steps, vec![50, 100, 120]);
    let k = f.steps.iter().position(|&s| s == 120).unwrap();
    let exact = orchestrator::analysis::folder::read_fields(&d, 120, 50, 50).unwrap();
    for (l, values) in [&exact.target, &exact.obstacle, &exact.path].into_iter().enumerate() {
        let (lo, hi, codes) = f.layer(k, l);
        let half = (f64::from(hi) - f64::from(lo)) / 255.0 * 0.5 + 1e-6 * f64::from(hi).abs().max(1e-300);
        for (i, (v, c)) in values.iter().zip(codes).enumerate() {
            let back = orchestrator::frames::dequantize_linear(lo, hi, *c);
            assert!((back - v).abs() <= half, "layer {l} cell {i}: {v} came back as {back} (code {c}, range {lo}..{hi})");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}
