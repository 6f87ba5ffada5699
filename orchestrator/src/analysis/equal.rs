//! Whether two run folders hold the same run: every file byte for byte, except
//! `agents.json` (pids), the `"runtime"` object of `summary.json` (wall-clock and process
//! figures) and the fault events of `events.jsonl` (`agent_died`, `agent_restarted`,
//! `agent_lost`, also on their one line of `view.html`): the equivalence rule of
//! ARCHITECTURE.md. The completion marker `complete.json` is compared like any file: it holds
//! no time or pid.

use std::path::{Path, PathBuf};

fn files(d: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut v = Vec::new();
    let mut stack = vec![d.to_path_buf()];
    while let Some(p) = stack.pop() {
        for e in std::fs::read_dir(&p)? {
            let q = e?.path();
            if q.is_dir() {
                stack.push(q);
            } else {
                v.push(q.strip_prefix(d).expect("under d").to_path_buf());
            }
        }
    }
    v.retain(|p| p != Path::new("agents.json"));
    v.sort();
    Ok(v)
}

/// The model lines of `events.jsonl`: all but the fault events.
pub fn model_events(text: &str) -> Vec<&str> {
    text.lines().filter(|l| !l.contains("\"event\":\"agent_")).collect()
}

/// The lines of `view.html` but the one that carries the fault events.
fn model_page(text: &str) -> Vec<&str> {
    text.lines().filter(|l| !l.contains("<script id=\"fault-events\"")).collect()
}

/// How many files of `d` the comparison looks at.
pub fn compared(d: &Path) -> std::io::Result<usize> {
    Ok(files(d)?.len())
}

fn ctx(d: &Path) -> impl Fn(std::io::Error) -> std::io::Error + '_ {
    move |e| std::io::Error::new(e.kind(), format!("{}: {e}", d.display()))
}

/// The files in which `a` and `b` differ (a file in only one of them counts); empty if the
/// two are the same run. An unreadable folder is an error naming it.
pub fn differences(a: &Path, b: &Path) -> std::io::Result<Vec<String>> {
    let (fa, fb) = (files(a).map_err(ctx(a))?, files(b).map_err(ctx(b))?);
    let mut diff: Vec<String> =
        fa.iter().chain(&fb).filter(|f| !fa.contains(f) || !fb.contains(f)).map(|f| f.display().to_string()).collect();
    for f in fa.iter().filter(|f| fb.contains(f)) {
        let (x, y) = (std::fs::read(a.join(f)).map_err(ctx(a))?, std::fs::read(b.join(f)).map_err(ctx(b))?);
        let same = if f == Path::new("summary.json") {
            let strip = |v: &[u8]| {
                serde_json::from_slice::<serde_json::Value>(v).ok().map(|mut j| {
                    j.as_object_mut().map(|o| o.remove("runtime"));
                    j
                })
            };
            strip(&x).is_some() && strip(&x) == strip(&y)
        } else if f == Path::new("events.jsonl") {
            model_events(&String::from_utf8_lossy(&x)) == model_events(&String::from_utf8_lossy(&y))
        } else if f == Path::new("view.html") {
            model_page(&String::from_utf8_lossy(&x)) == model_page(&String::from_utf8_lossy(&y))
        } else {
            x == y
        };
        if !same {
            diff.push(f.display().to_string());
        }
    }
    diff.sort();
    diff.dedup();
    Ok(diff)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runtime_pids_and_fault_events_are_ignored_everything_else_counts() {
        let root = std::env::temp_dir().join(format!("swarm-equal-{}", std::process::id()));
        let (a, b) = (root.join("a"), root.join("b"));
        for d in [&a, &b] {
            std::fs::create_dir_all(d.join("fields")).unwrap();
            std::fs::write(d.join("fields/step_000001.csv"), "x,y\n").unwrap();
        }
        std::fs::write(a.join("summary.json"), r#"{"steps":3,"runtime":{"steps_per_s":1}}"#).unwrap();
        std::fs::write(b.join("summary.json"), r#"{"steps":3,"runtime":{"steps_per_s":2}}"#).unwrap();
        std::fs::write(a.join("events.jsonl"), "{\"event\":\"target_found\"}\n").unwrap();
        std::fs::write(b.join("events.jsonl"), "{\"event\":\"agent_died\"}\n{\"event\":\"target_found\"}\n").unwrap();
        std::fs::write(a.join("agents.json"), "1").unwrap();
        assert_eq!(differences(&a, &b).unwrap(), Vec::<String>::new());
        // the completion marker is a file like any other
        crate::schema::mark_complete(&a).unwrap();
        assert_eq!(differences(&a, &b).unwrap(), vec!["complete.json"]);
        crate::schema::mark_complete(&b).unwrap();
        assert_eq!(differences(&a, &b).unwrap(), Vec::<String>::new());
        std::fs::write(b.join("summary.json"), r#"{"steps":4,"runtime":{}}"#).unwrap();
        std::fs::write(b.join("fields/step_000001.csv"), "x,y\n1,2\n").unwrap();
        std::fs::write(b.join("extra.csv"), "").unwrap();
        assert_eq!(differences(&a, &b).unwrap(), vec!["extra.csv", "fields/step_000001.csv", "summary.json"]);
        assert!(differences(&a, &root.join("missing")).unwrap_err().to_string().contains("missing"));
        let _ = std::fs::remove_dir_all(&root);
    }
}
