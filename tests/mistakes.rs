//! The mistakes a new user makes, each with the message it must get: one
//! line in the user's terms (the `--set` argument, not the file, for an
//! override; the nearest valid key; types in words; the field the user set
//! when a relation fails; what is wrong with a path and which command makes
//! what is missing), exit status 2, nothing written.

mod common;

use common::tissue;
use std::path::Path;

const SMALL: [&str; 8] = [
    "--set",
    "model.n_cells=64",
    "--set",
    "run.duration=2",
    "--set",
    "run.relax=0.5",
    "--set",
    "observe.dynamics.max_lag=1",
];

/// Runs `args` in `dir`; returns (exit status, stderr).
fn attempt(dir: &Path, args: &[&str]) -> (i32, String) {
    let mut full = vec![];
    for a in args {
        full.push(a.replace("DIR", &dir.display().to_string()));
    }
    let refs: Vec<&str> = full.iter().map(String::as_str).collect();
    let o = tissue(&refs);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

#[test]
fn each_mistake_gets_its_message() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut small_run = vec!["run", "--out", "DIR/plain"];
    small_run.extend(SMALL);
    assert_eq!(attempt(dir, &small_run).0, 0);
    let mut traj = vec!["run", "--out", "DIR/traj", "--set", "trajectory.every=1"];
    traj.extend(SMALL);
    assert_eq!(attempt(dir, &traj).0, 0);
    assert_eq!(attempt(dir, &["render", "DIR/traj"]).0, 0);
    std::fs::write(dir.join("afile"), "").unwrap();
    std::fs::write(
        dir.join("twice.toml"),
        "[[axis]]\nkey = \"model.s0\"\nvalues = [3.8]\n[[axis]]\nkey = \"model.s0\"\nvalues = [3.9]\n",
    )
    .unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["check", "--set", "model.s00=3.9"],
            "error: --set model.s00=3.9: field `model.s00`: unknown field `s00`; did you mean `model.s0`?",
        ),
        (
            &["check", "--set", "modle.s0=3.9"],
            "error: --set modle.s0=3.9: field `modle`: unknown field `modle`; did you mean `model`?",
        ),
        (
            &["check", "--set", "model.n_cells=many"],
            "error: --set model.n_cells=many: field `model.n_cells`: invalid type: string \"many\", expected a whole number >= 0",
        ),
        (
            &["check", "--set", "model.v0=fast"],
            "error: --set model.v0=fast: field `model.v0`: invalid type: string \"fast\", expected a number",
        ),
        (
            &["check", "--set", "run.untangle=maybe"],
            "error: --set run.untangle=maybe: field `run.untangle`: invalid type: string \"maybe\", expected true or false",
        ),
        (
            &["check", "--set", "run.duration=1e400"],
            "error: --set `run.duration=1e400`: 1e400 is beyond the largest number (about 1.8e308)",
        ),
        (
            &["check", "--set", "run.dt=0.5"],
            "error: --set run.dt=0.5: field `t1.interval` = 0.05 is not allowed: must be a finite number >= run.dt = 0.5",
        ),
        (
            &["check", "--set", "model.kind=tvm"],
            "error: --set model.kind=tvm: field `model.v0` = 0.05 is not allowed: must be 0 for model.kind = \"tvm\"",
        ),
        (
            &["run", "--out", "DIR/afile"],
            "is a file, not a directory; choose another --out",
        ),
        (
            &["run", "--out", "DIR/plain"],
            "already exists and is not empty; choose another --out (or --force to replace an earlier output of the same command)",
        ),
        (
            &["run", "--resume", "DIR/nothere"],
            "nothere does not exist: --resume takes the directory of a stopped run",
        ),
        (
            &["run", "--resume", "DIR/afile"],
            "afile is a file, not a directory: --resume takes the directory of a stopped run",
        ),
        (
            &["analyze", "DIR/plain"],
            "has no trajectory: `tissue analyze` needs frames, which a run writes with a [trajectory] table (for example `tissue run --set trajectory.every=1`)",
        ),
        (
            &["render", "DIR/nothere"],
            "is not a run directory (no scene.toml); `tissue render` reads the directory a `tissue run` wrote",
        ),
        (
            &["render", "DIR/traj"],
            "render already exists and is not empty; choose another --out (or --force",
        ),
        (
            &["run", "--out", "DIR/traj", "--force"],
            "holds `render`, which the command does not write; remove it or choose another --out",
        ),
        (
            &["sweep", "plan", "DIR/twice.toml"],
            "axis model.s0 appears twice",
        ),
        (
            &["sweep", "slurm", "DIR/twice.toml", "--out", "DIR/sw", "--mem", "lots"],
            "--mem lots is not allowed: must be a size as sbatch takes it",
        ),
        (
            &["sweep", "slurm", "DIR/twice.toml", "--out", "DIR/sw", "--sbatch-line", "mem=4G"],
            "--sbatch-line \"mem=4G\" is not allowed: must be one sbatch option on one line",
        ),
    ];
    let mut failures = Vec::new();
    for (args, needle) in cases {
        let (code, err) = attempt(dir, args);
        let one_line = err.trim_end().lines().count() == 1;
        if code != 2 || !err.contains(needle) || !one_line {
            failures.push(format!("{args:?}: exit {code}, stderr:\n{err}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Nothing was written by the refused commands.
    assert!(!dir.join("nothere").exists());
    assert_eq!(std::fs::read(dir.join("afile")).unwrap(), b"");
}

/// `--force` replaces an earlier output of the same command, and the
/// default output names of two runs started in the same second differ.
#[test]
fn force_replaces_and_default_names_do_not_collide() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut traj = vec!["run", "--out", "DIR/traj", "--set", "trajectory.every=1"];
    traj.extend(SMALL);
    assert_eq!(attempt(dir, &traj).0, 0);
    for cmd in [
        &["render", "DIR/traj"][..],
        &["analyze", "DIR/traj"],
        &["export", "DIR/traj", "--vtk"],
    ] {
        assert_eq!(attempt(dir, cmd).0, 0, "{cmd:?}");
        let mut again = cmd.to_vec();
        again.push("--force");
        let (code, err) = attempt(dir, &again);
        assert_eq!(code, 0, "{again:?}: {err}");
    }
    assert!(dir.join("traj/render/tissue.gif").is_file());
    assert!(
        dir.join("traj/scene.toml").is_file(),
        "the run's inputs stay"
    );
    let mut run = vec!["run", "--out", "DIR/traj", "--force"];
    run.extend(SMALL);
    let (code, err) = attempt(dir, &run);
    assert_eq!(
        code, 2,
        "the run directory holds render/, which run does not write: {err}"
    );
    // Two default-named runs in one second.
    let exe = env!("CARGO_BIN_EXE_tissue");
    let spawn = || {
        std::process::Command::new(exe)
            .current_dir(dir)
            .arg("run")
            .args(SMALL)
            .output()
            .unwrap()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(spawn);
        let b = s.spawn(spawn);
        (a.join().unwrap(), b.join().unwrap())
    });
    assert!(a.status.success() && b.status.success());
    let names: Vec<_> = std::fs::read_dir(dir.join("runs")).unwrap().collect();
    assert_eq!(names.len(), 2);
}

/// `tissue check` with no scene checks the embedded one, and `--print`
/// shows every key with the default beside a changed value.
#[test]
fn check_takes_the_embedded_scene_and_prints_it() {
    let o = tissue(&["check", "--print", "--set", "model.s0=3.9"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.lines()
            .any(|l| l.starts_with("model.s0 = 3.9") && l.ends_with("# default: 3.95")),
        "{out}"
    );
    assert!(out.lines().any(|l| l == "model.kind = \"avm\""), "{out}");
    assert!(out.contains("ok: avm with 300 cells"));
}

/// `sweep run` prints a line per finished point and `sweep status` counts
/// the points by state from the files.
#[test]
fn a_sweep_says_how_far_it_is() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let base = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/avm.toml");
    std::fs::write(
        dir.join("sw.toml"),
        format!(
            "base = \"{base}\"\nreplicas = 2\nset = [\"model.n_cells=64\", \"run.duration=2\", \
             \"run.relax=0.5\", \"observe.dynamics.max_lag=1\"]\n[[axis]]\nkey = \"model.v0\"\nvalues = [0.05, 0.1]\n"
        ),
    )
    .unwrap();
    let sw = dir.join("sw").display().to_string();
    let file = dir.join("sw.toml").display().to_string();
    let o = tissue(&["sweep", "run", &file, "--out", &sw, "--jobs", "1"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with("point ")).collect();
    assert_eq!(lines.len(), 4, "{out}");
    assert!(
        lines[3].contains("complete in") && lines[3].contains("4 of 4 done"),
        "{out}"
    );
    std::fs::remove_dir_all(
        dir.join("sw/points")
            .read_dir()
            .unwrap()
            .last()
            .unwrap()
            .unwrap()
            .path(),
    )
    .unwrap();
    let o = tissue(&["sweep", "status", &sw]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.starts_with("4 points: 3 complete, 0 failed, 0 interrupted, 0 started (running, or killed), 1 pending"), "{out}");
    assert!(out.contains("the rest: about"), "{out}");
}
