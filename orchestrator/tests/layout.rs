//! The orchestrator's two module trees import each other in neither direction: the runtime
//! (clock, supervision, recording) never draws or reads a folder back, and the analysis
//! (folders in, pictures and text out) never runs a model. Only `lib.rs` and
//! `experiments/` compose them.

use std::path::Path;

fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push((p.display().to_string(), std::fs::read_to_string(&p).unwrap()));
        }
    }
}

/// Lines of code (not comments) under `tree` that name `crate::<other>`.
fn crossings(tree: &str, others: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(tree);
    let mut files = Vec::new();
    sources(&root, &mut files);
    assert!(!files.is_empty(), "no sources under {}", root.display());
    let mut bad = Vec::new();
    for (path, text) in files {
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            if others.iter().any(|o| code.contains(&format!("crate::{o}"))) {
                bad.push(format!("{path}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    bad
}

#[test]
fn runtime_never_imports_analysis() {
    let bad = crossings("runtime", &["analysis", "experiments", "run("]);
    assert!(bad.is_empty(), "the runtime reaches into the analysis:\n{}", bad.join("\n"));
}

#[test]
fn analysis_never_imports_runtime() {
    let bad = crossings("analysis", &["runtime", "experiments", "run("]);
    assert!(bad.is_empty(), "the analysis reaches into the runtime:\n{}", bad.join("\n"));
}
