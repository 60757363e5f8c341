//! Helpers shared by the command-line tests.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::Path;
use std::process::{Command, Output};

/// Runs the `tissue` binary with `args`.
pub fn tissue(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tissue"))
        .args(args)
        .output()
        .expect("the binary runs")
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
