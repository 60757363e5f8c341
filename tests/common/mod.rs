//! Helpers shared by the command-line tests.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `tissue` binary with `args`.
pub fn tissue(args: &[&str]) -> Output {
    tissue_with_threads(args, None)
}

/// Runs the `tissue` binary with `args` and, when given, that many worker
/// threads (`RAYON_NUM_THREADS`).
pub fn tissue_with_threads(args: &[&str], threads: Option<&str>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tissue"));
    cmd.args(args);
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t);
    }
    cmd.output().expect("the binary runs")
}

/// `tissue run SCENE --out OUT EXTRA...`, asserting success.
pub fn run_ok(scene: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = tissue(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Every file under `dir`, as paths relative to it, sorted.
pub fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// A run directory's `summary.json` without the fields that hold timings
/// (which must all be there).
pub fn summary_without_timings(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let obj = v.as_object_mut().unwrap();
    for k in [
        "wall_seconds",
        "relax_seconds",
        "loop_seconds",
        "steps_per_second",
        "microseconds_per_cell_step",
        "threads",
    ] {
        assert!(obj.remove(k).is_some(), "summary lacks {k}");
    }
    v
}

/// Every file under `dir` (relative paths, sorted) but the ones that hold
/// timings or dates.
pub fn files(dir: &Path) -> Vec<PathBuf> {
    walk(dir)
        .into_iter()
        .filter(|p| {
            !["summary.json", "meta.json"].contains(&p.file_name().unwrap().to_str().unwrap())
        })
        .collect()
}

/// Asserts that runs `a` and `b` wrote the same files with the same bytes
/// (a trajectory and a final state among them), timings and dates aside.
pub fn assert_same_outputs(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(fa, fb, "different files");
    assert!(
        fa.iter().any(|f| f.starts_with("trajectory")) && fa.iter().any(|f| f.starts_with("final"))
    );
    for f in &fa {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{} differs after resume", f.display());
    }
    assert_eq!(summary_without_timings(a), summary_without_timings(b));
}
