//! `tissue sweep`: a sweep equals its points run one by one, survives a
//! SIGKILL, lets `--index` tasks run side by side, collects known
//! summaries into the known tables and fit, and refuses bad input.

mod common;

use common::{summary_without_timings, tissue};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A sweep of 2 s0 x 2 replicas on 36 cells, a few seconds in all, with a
/// checkpoint every 100 steps.
const SWEEP: &str = r#"
replicas = 2
set = ["model.n_cells=36", "run.duration=6", "run.relax=1", "run.checkpoint_every=100"]

[[axis]]
key = "model.s0"
values = [3.8, 3.95]
"#;

fn write_sweep(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// `tissue sweep ACTION SWEEP --out OUT EXTRA...`.
fn sweep_cmd(action: &str, sweep: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "sweep",
        action,
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    tissue(&args)
}

fn ok(o: std::process::Output) -> String {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn point_dirs(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

/// The arrays of a run directory (final state and observables), by name.
fn arrays(run: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for sub in ["final", "observables"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(run.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for f in files {
            out.push((
                format!("{sub}/{}", f.file_name().unwrap().to_string_lossy()),
                std::fs::read(&f).unwrap(),
            ));
        }
    }
    out
}

fn assert_same_points(a: &Path, b: &Path) {
    let (pa, pb) = (point_dirs(a), point_dirs(b));
    assert_eq!(pa.len(), pb.len());
    for (x, y) in pa.iter().zip(&pb) {
        assert_eq!(x.file_name(), y.file_name());
        assert_eq!(
            summary_without_timings(x),
            summary_without_timings(y),
            "{}",
            x.display()
        );
        assert!(arrays(x) == arrays(y), "{} differs", x.display());
    }
}

/// Two workers give what `tissue run` gives for each point's scene.
#[test]
fn a_sweep_with_two_jobs_equals_its_points_run_one_by_one() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), SWEEP);
    let out = dir.path().join("sw");
    let text = ok(sweep_cmd("run", &sweep, &out, &["--jobs", "2"]));
    assert!(text.contains("4 points: 4 run now"), "{text}");
    for p in point_dirs(&out) {
        let single = dir.path().join(p.file_name().unwrap());
        ok(tissue(&[
            "run",
            p.join("scene.toml").to_str().unwrap(),
            "--out",
            single.to_str().unwrap(),
        ]));
        assert_eq!(
            summary_without_timings(&p),
            summary_without_timings(&single)
        );
        assert!(arrays(&p) == arrays(&single));
    }
    // Run again: nothing to do.
    let again = ok(sweep_cmd("run", &sweep, &out, &[]));
    assert!(again.contains("0 run now, 4 already complete"), "{again}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert!(manifest["points"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["status"] == "complete"));
}

/// Killed outright (SIGKILL) while its points run and run again, a sweep
/// ends with every point equal to an uninterrupted sweep's.
#[cfg(unix)]
#[test]
fn a_sweep_killed_and_run_again_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let long = SWEEP.replace("run.duration=6", "run.duration=60");
    let sweep = write_sweep(dir.path(), &long);
    let whole = dir.path().join("whole");
    ok(sweep_cmd("run", &sweep, &whole, &["--jobs", "2"]));
    let killed = dir.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tissue"))
        .args([
            "sweep",
            "run",
            sweep.to_str().unwrap(),
            "--out",
            killed.to_str().unwrap(),
            "--jobs",
            "2",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Killed once some point has a checkpoint and before the sweep ends.
    let start = std::time::Instant::now();
    let has_checkpoint = || {
        killed.join("points").exists()
            && point_dirs(&killed)
                .iter()
                .any(|p| p.join("checkpoint.json").exists())
    };
    while !has_checkpoint() {
        assert!(start.elapsed().as_secs() < 60, "no checkpoint appeared");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let unfinished = point_dirs(&killed)
        .iter()
        .filter(|p| !p.join("summary.json").exists())
        .count();
    assert!(unfinished > 0, "the sweep ended before the kill");
    let text = ok(sweep_cmd("run", &sweep, &killed, &["--jobs", "2"]));
    assert!(text.contains("0 failed, 0 unfinished"), "{text}");
    assert_same_points(&whole, &killed);
}

/// Four `--index` tasks started at once on a new directory (what a job
/// array does) leave a valid manifest and four complete points.
#[test]
fn index_tasks_started_together_share_the_directory_safely() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), SWEEP);
    let out = dir.path().join("sw");
    let children: Vec<_> = (0..4)
        .map(|k| {
            Command::new(env!("CARGO_BIN_EXE_tissue"))
                .args([
                    "sweep",
                    "run",
                    sweep.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                    "--index",
                    &k.to_string(),
                ])
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    // All four are running (or done) before the first is waited for.
    for c in children {
        ok(c.wait_with_output().unwrap());
    }
    let text = ok(sweep_cmd("run", &sweep, &out, &[]));
    assert!(text.contains("0 run now, 4 already complete"), "{text}");
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// `collect` on a sweep directory whose summaries were written by hand:
/// the table holds them, tau_alpha is empty where it was not reached (its
/// lower bound in its own column), and the collapse fit gives the C2 and
/// error computed by hand.
#[test]
fn collect_gives_the_known_table_and_fit() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(
        dir.path(),
        r#"
set = ["model.n_cells=36", "run.duration=6"]
[[axis]]
key = "model.s0"
values = [3.9]
[[axis]]
key = "cycling.tau_delta"
values = [100.0, 200.0, 1e12]
"#,
    );
    let out = dir.path().join("sw");
    // `slurm` writes the manifest (and the script) without running.
    ok(sweep_cmd("slurm", &sweep, &out, &[]));
    // tau_alpha0 = 1000; at tau_delta = 100, 200: 1/tau = 1/1000 + c/td
    // with c = 1.5 and 2.5 (tau = 62.5, 74.07...). Fit through the origin
    // of v = c u, u = (0.01, 0.005), v = (0.015, 0.0125):
    // C2 = (1.5e-4 + 6.25e-5) / (1e-4 + 2.5e-5) = 1.7, residuals
    // (-0.002, 0.004), rss = 2e-5, se = sqrt(2e-5 / 1 / 1.25e-4) = 0.4.
    let taus = [
        1.0 / (1e-3 + 1.5 / 100.0),
        1.0 / (1e-3 + 2.5 / 200.0),
        1000.0,
    ];
    let events = [10.0, 5.0, 0.0];
    let verdicts = ["aging", "stationary", "too short to tell"];
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    for (k, point) in manifest["points"].as_array().unwrap().iter().enumerate() {
        let p = out.join("points").join(point["name"].as_str().unwrap());
        std::fs::create_dir_all(&p).unwrap();
        let s = serde_json::json!({
            "status": "complete", "n_cells": 36, "tau_alpha": taus[k], "tau_alpha_raw": taus[k],
            "diffusion_fit": {"diffusion": 1e-3, "long_time_alpha": 0.95, "subdiffusive": false},
            "mean_shape_index": 3.9, "t1_rate": 0.01, "wall_seconds": 1.0,
            "cycling": {"events": events[k]},
            "stationarity": {"verdict": verdicts[k], "reason": "hand-made"}
        });
        std::fs::write(p.join("summary.json"), s.to_string()).unwrap();
    }
    let text = ok(tissue(&["sweep", "collect", out.to_str().unwrap()]));
    assert!(
        text.contains("C2 (pooled): 1.7000 +- 0.4000 over 2 points"),
        "{text}"
    );
    let fits: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("collapse.json")).unwrap()).unwrap();
    let pooled = fits.as_array().unwrap().last().unwrap();
    assert!((pooled["c2"].as_f64().unwrap() - 1.7).abs() < 1e-9);
    assert!((pooled["c2_se"].as_f64().unwrap() - 0.4).abs() < 1e-9);
    let table = std::fs::read_to_string(out.join("table.csv")).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 4);
    assert!(
        rows[0].starts_with("index,name,model.s0,cycling.tau_delta,replica,seed,status,tau_alpha,")
    );
    assert!(rows[3].contains(",complete,1000,1000,,"), "{}", rows[3]);
    // Each run's verdict in its row, and the counts per point.
    let header: Vec<&str> = rows[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (k, row) in rows[1..].iter().enumerate() {
        assert_eq!(
            row.split(',').nth(col("stationarity")),
            Some(verdicts[k]),
            "{row}"
        );
    }
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let header: Vec<&str> = points.lines().next().unwrap().split(',').collect();
    let at = |row: &str, name: &str| {
        let k = header.iter().position(|h| *h == name).unwrap();
        row.split(',').nth(k).unwrap().to_string()
    };
    let counts: Vec<(String, String)> = points
        .lines()
        .skip(1)
        .map(|r| (at(r, "stationary"), at(r, "aging")))
        .collect();
    let expected =
        [("0", "1"), ("1", "0"), ("0", "0")].map(|(a, b)| (a.to_string(), b.to_string()));
    assert_eq!(counts, expected);
    assert!(out.join("plots/collapse.png").exists());
}

/// The iso-tau table on hand-made summaries. AVM tau_alpha 1000, 100, 10
/// and SPV 300, 30, 3 at s0 = 3.8, 3.9, 4.0 (log10 tau falls by one per
/// 0.1 of s0): tau_alpha0 = 10^1.5 lies between the AVM's 3.9 and 4.0 at
/// s0 = 3.9 + (1.5 - 2) / (1 - 2) * 0.1 = 3.95, and 10^2 between the SPV's
/// 3.8 and 3.9 at 3.8 + (2 - log10 300) / (-1) * 0.1 = 3.8477...; the
/// half decades run from 10^0.5 (the SPV's smallest, 3) to 10^3 (the
/// AVM's largest), five for the AVM (10^1 to 10^3) and four for the SPV
/// (10^0.5 to 10^2). An unresolved point takes no part.
#[test]
fn collect_places_the_models_at_equal_tau_alpha() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(
        dir.path(),
        "set = [\"model.n_cells=36\", \"run.duration=6\"]\n[[axis]]\nkey = \"model.kind\"\nvalues = [\"avm\", \"spv\"]\n[[axis]]\nkey = \"model.s0\"\nvalues = [3.8, 3.9, 4.0, 4.1]\n",
    );
    let out = dir.path().join("sw");
    ok(sweep_cmd("slurm", &sweep, &out, &[]));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    for point in manifest["points"].as_array().unwrap() {
        let name = point["name"].as_str().unwrap();
        let values = point["values"].to_string();
        let spv = values.contains("spv");
        let s0 = [3.8, 3.9, 4.0, 4.1]
            .into_iter()
            .find(|s| values.contains(&format!("{s}")))
            .unwrap();
        let k = ((s0 - 3.8) / 0.1_f64).round() as i32;
        let tau = if spv { 300.0 } else { 1000.0 } * 10f64.powi(-k);
        // s0 = 4.1 unresolved: its made-up 10^-1 must not count.
        let tau = (k < 3).then_some(tau);
        let p = out.join("points").join(name);
        std::fs::create_dir_all(&p).unwrap();
        let alpha = if spv { 0.95 } else { 0.8 + 0.05 * k as f64 };
        let s = serde_json::json!({
            "status": "complete", "n_cells": 36, "tau_alpha": tau,
            "diffusion_fit": {"diffusion": 1e-3, "long_time_alpha": alpha, "subdiffusive": alpha < 0.9}
        });
        std::fs::write(p.join("summary.json"), s.to_string()).unwrap();
    }
    let text = ok(tissue(&["sweep", "collect", out.to_str().unwrap()]));
    assert!(
        text.contains("iso_tau.csv: the s0 of 9 (group, tau_alpha0) pairs"),
        "{text}"
    );
    let table = std::fs::read_to_string(out.join("iso_tau.csv")).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next(),
        Some("group,tau_alpha0,s0,s0_below,tau_below,s0_above,tau_above")
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let find = |group: &str, tau: f64| {
        rows.iter()
            .find(|r| r[0] == group && (r[1].parse::<f64>().unwrap() / tau - 1.0).abs() < 1e-12)
            .unwrap_or_else(|| panic!("{group} at {tau}: {table}"))
    };
    let avm = find("kind=avm", 10f64.powf(1.5));
    assert!(
        (avm[2].parse::<f64>().unwrap() - 3.95).abs() < 1e-12,
        "{avm:?}"
    );
    assert_eq!((avm[3].as_str(), avm[5].as_str()), ("3.9", "4.0"));
    let spv = find("kind=spv", 100.0);
    let expected = 3.8 + (2.0 - 300f64.log10()) / -1.0 * 0.1;
    assert!(
        (spv[2].parse::<f64>().unwrap() - expected).abs() < 1e-12,
        "{spv:?}"
    );
    let count = |g: &str| rows.iter().filter(|r| r[0] == g).count();
    assert_eq!((count("kind=avm"), count("kind=spv")), (5, 4));
    assert!(out.join("plots/alpha_against_tau_alpha.png").exists());
    assert!(out.join("plots/alpha_against_tau_alpha.svg").exists());
}

/// A run whose Q(t) never fell below 1/e: no tau_alpha, its lower bound.
#[test]
fn collect_never_makes_up_a_tau_alpha() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(
        dir.path(),
        "set = [\"model.n_cells=36\", \"run.duration=3\", \"run.relax=1\"]\n[[axis]]\nkey = \"model.s0\"\nvalues = [3.6, 3.7]\n",
    );
    let out = dir.path().join("sw");
    ok(sweep_cmd("run", &sweep, &out, &[]));
    let text = ok(tissue(&["sweep", "collect", out.to_str().unwrap()]));
    assert!(
        text.contains("0 of the complete runs resolved tau_alpha"),
        "{text}"
    );
    let table = std::fs::read_to_string(out.join("table.csv")).unwrap();
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for row in table.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[col("tau_alpha")], "", "{row}");
        let bound: f64 = cells[col("tau_alpha_lower_bound")].parse().unwrap();
        assert!(bound > 0.5 && bound <= 3.0, "{row}");
    }
    assert!(out.join("plots/overlap_family.png").exists());
}

/// Bad input: one line, exit status 2, nothing written.
#[test]
fn bad_sweeps_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[[axis]]\nkey = \"model.nope\"\nvalues = [1]\n", "nope"),
        ("[[axis]]\nkey = \"model.s0\"\nvalues = [-1.0]\n", "point 0 (model.s0=-1.0)"),
        ("[[axis]]\nkey = \"model.s0\"\nvalues = []\n", "values is empty"),
        (
            "[[axis]]\nkey = \"model.s0\"\nvalues = [3.8]\nzip = \"a\"\n[[axis]]\nkey = \"model.v0\"\nvalues = [0.1, 0.2]\nzip = \"a\"\n",
            "equal lengths",
        ),
        ("colour = 1\n", "unknown field"),
    ];
    for (text, needle) in cases {
        let sweep = write_sweep(dir.path(), text);
        let out = dir.path().join("never");
        for args in [
            vec!["sweep", "plan", sweep.to_str().unwrap()],
            vec![
                "sweep",
                "run",
                sweep.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        ] {
            let o = tissue(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{text}: {err}");
            assert!(
                err.contains(needle) && err.lines().count() == 1,
                "{text}: {err}"
            );
            assert!(!out.exists(), "{text}: something was written");
        }
    }
    // --index out of range, and a directory made by another sweep.
    let sweep = write_sweep(dir.path(), SWEEP);
    let out = dir.path().join("sw");
    let o = sweep_cmd("run", &sweep, &out, &["--index", "4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("--index 4 is out of range: the sweep has points 0 to 3"));
    assert!(!out.exists());
    ok(sweep_cmd("slurm", &sweep, &out, &[]));
    let other = write_sweep(dir.path(), &SWEEP.replace("3.95", "3.9"));
    let o = sweep_cmd("run", &other, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("was made by another sweep: point 2"), "{err}");
    assert!(!out.join("points").join("0002-s0=3.9-r0").exists());
}

/// `sweep slurm` writes a job array of one task per point whose tasks run
/// `sweep run --index`, with a time limit from the estimate.
#[test]
fn the_slurm_script_is_one_array_task_per_point() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), SWEEP);
    let out = dir.path().join("sw");
    let text = ok(sweep_cmd(
        "slurm",
        &sweep,
        &out,
        &["--partition", "short", "--max-parallel", "3"],
    ));
    assert!(
        text.trim().starts_with("sbatch ") && text.trim().ends_with("submit.sbatch"),
        "{text}"
    );
    let script = std::fs::read_to_string(out.join("submit.sbatch")).unwrap();
    for needle in [
        "#SBATCH --array=0-3%3",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --partition=short",
        "#SBATCH --time=0:02:00",
        "sweep run",
        "--index \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(script.contains(needle), "{needle} missing:\n{script}");
    }
}
